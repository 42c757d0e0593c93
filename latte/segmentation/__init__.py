"""Camera instance segmentation: the Segmenter protocol and its sources."""
