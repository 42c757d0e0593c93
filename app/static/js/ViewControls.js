// How the points are drawn: coloured by height, reflectance or fusion instance, ground shown or not.
// Fusion instance colours come from the segmentation route: explained, not faked, when it is missing.

export class ViewControls {
  // colour: the #colour menu; ground: the #show-ground checkbox; maskSource(): the camera panel's.
  constructor({ editor, viewer, api, status, colour, ground, maskSource }) {
    Object.assign(this, { editor, viewer, api, status, colour, ground, maskSource });
    colour.addEventListener('change', (e) => this.setColour(e.target.value));
    ground.addEventListener('change', (e) => viewer.setShowGround(e.target.checked));
    editor.addEventListener('frameLoaded', () => {
      viewer.instances = null;
      if (viewer.colourMode === 'instance') { viewer.colourMode = 'height'; colour.value = 'height'; }
    });
  }

  async setColour(mode) {
    const { viewer, editor } = this;
    if (mode !== 'instance') { viewer.setColourMode(mode); return; }
    try {
      const result = await this.api.segmentation(editor.seq, editor.frame, this.maskSource());
      viewer.setInstances(result.point_instances);
      viewer.setColourMode('instance');
    } catch (error) {
      this.colour.value = viewer.colourMode;
      this.status(`Fusion instance colours are unavailable: ${error.message}`, 'warn', 8000);
    }
  }

  toggleGround() {
    this.viewer.setShowGround(!this.viewer.showGround);
    this.ground.checked = this.viewer.showGround;
  }

  toggleColour() {
    const mode = this.viewer.colourMode === 'height' ? 'reflectance' : 'height';
    this.setColour(mode);
    this.colour.value = mode;
  }
}
