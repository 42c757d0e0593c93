"""The export and import formats (a light module: the CLI's --help names them without loading anything)."""

# label_2/<frame>.txt, label_02/<sequence>.txt, the tool's own, SUSTechPOINTS' label/<frame>.json
FORMATS = ("kitti", "kitti_tracking", "json", "sustechpoints")
JSON_FORMAT = "latte-annotations"  # the "format" field of a json export
