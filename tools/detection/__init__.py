"""Mask R-CNN retraining and evaluation on COCO-format data (torchvision's model and training pieces).

``python -m tools.detection.train``, ``python -m tools.detection.evaluate``,
``python -m tools.detection.infer``; each has ``--help``.  Checkpoints load in the app
as its Mask R-CNN (``latte serve --maskrcnn-weights CHECKPOINT``).
"""
