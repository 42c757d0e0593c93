"""Researchers' tools: synthetic COCO datasets (``synth_coco``) and Mask R-CNN retraining (``detection``).

Run them from the repository root as modules, e.g. ``python -m tools.synth_coco.compose --help``.
"""
