"""latte: semi-automated annotation of LiDAR point clouds with camera fusion.

The package is a pure library (numpy, scipy, torch); the Flask app in ``app/``
is its client and nothing here imports Flask.
"""

__version__ = "0.1.0"
