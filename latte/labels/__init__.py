"""Label classes, the keyword table, and label file formats (KITTI, JSON)."""
