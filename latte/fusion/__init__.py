"""Camera fusion: masks onto points, class votes for boxes, object crops."""
