"""Export saved annotations to label files, and import existing labels as a start.

Formats: ``kitti`` (object ``label_2/<frame>.txt``, camera frame through each
frame's calibration), ``kitti_tracking`` (``label_02/<sequence>.txt`` with frame
and track ids) and ``json`` (the store's own format, lossless).

What only a human can know (the hand-drawn 2D box, truncation, occlusion) is
kept from an import in the box's ``attributes["kitti"]`` together with the box
it belonged to; an export writes those values back while the box is unchanged,
and computes the 2D box and truncation by projection otherwise.  Boxes without a
label, or outside the camera's view for the object format, are reported and not
written: no class is ever made up.
"""

from latte.exchange.common import ExchangeError
from latte.exchange.export import ExportResult, export_sequence
from latte.exchange.imports import ImportResult, import_sequence, reference_boxes
from latte.exchange.kitti_object import NotWritten, kitti_fields, to_kitti_object
from latte.labels.formats import FORMATS

__all__ = ["FORMATS", "ExchangeError", "ExportResult", "ImportResult", "NotWritten", "export_sequence",
           "import_sequence", "kitti_fields", "reference_boxes", "to_kitti_object"]
