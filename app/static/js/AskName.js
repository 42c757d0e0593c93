// The annotator's name, asked once: before the first save of a browser that has none.  "Save without
// a name" is remembered too (asked once, never again); the name field in the header changes it later.

const NAME_PATTERN = /^[A-Za-z0-9][A-Za-z0-9 ._@+-]{0,62}[A-Za-z0-9._-]?$/; // the server's rule (latte.store)
const ASKED = 'latte.userAsked';

export class AskName {
  // dialog: #ask-name; hasName(): whether a name is set; setName(name): take the name given.
  constructor(dialog, hasName, setName) {
    this.dialog = dialog;
    this.hasName = hasName;
    this.setName = setName;
  }

  // Resolves when the save may go on: at once where a name is set or it was asked before.
  once() {
    if (this.hasName() || localStorage.getItem(ASKED)) return Promise.resolve();
    const form = this.dialog.querySelector('form');
    const input = form.elements.name;
    const why = this.dialog.querySelector('.why');
    const skip = this.dialog.querySelector('.skip');
    this.dialog.hidden = false;
    input.focus();
    return new Promise((resolve) => {
      const done = (name) => {
        localStorage.setItem(ASKED, '1');
        if (name) this.setName(name);
        this.dialog.hidden = true;
        form.onsubmit = null;
        skip.onclick = null;
        resolve();
      };
      form.onsubmit = (event) => {
        event.preventDefault();
        const name = input.value.trim();
        if (!NAME_PATTERN.test(name)) {
          why.textContent = '1-64 letters, digits, spaces and ._@+-, starting with a letter or digit.';
          why.hidden = false;
          return;
        }
        done(name);
      };
      skip.onclick = () => done(null);
    });
  }
}
