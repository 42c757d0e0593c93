"""The export and import formats (a light module: the CLI's --help names them without loading anything)."""

FORMATS = ("kitti", "kitti_tracking", "json")  # label_2/<frame>.txt, label_02/<sequence>.txt, the tool's own
JSON_FORMAT = "latte-annotations"  # the "format" field of a json export
