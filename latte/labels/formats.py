"""The export and import formats (a light module: the CLI's --help names them without loading anything)."""

# label_2/<frame>.txt, label_02/<sequence>.txt, the tool's own, SUSTechPOINTS' label/<frame>.json,
# SemanticKITTI's labels/<frame>.label (point-wise)
FORMATS = ("kitti", "kitti_tracking", "json", "sustechpoints", "semantickitti")
JSON_FORMAT = "latte-annotations"  # the "format" field of a json export
