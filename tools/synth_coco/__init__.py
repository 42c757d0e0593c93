"""Synthetic COCO instance datasets: foreground cut-outs pasted on backgrounds, masks, COCO JSON.

``compose`` makes the images, colour masks, ``mask_definitions.json`` and
``dataset_info.json``; ``coco_json`` turns those into ``coco_instances.json``.
"""
