"""Carrying boxes into the next frame: a Kalman filter per track, then a re-fit on the points."""
