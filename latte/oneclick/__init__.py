"""One-click boxes: grow the clicked point's cluster, then fit a tight oriented box.

One module per step: :mod:`~latte.oneclick.index` (the frame's points and KD-trees),
:mod:`~latte.oneclick.cluster` (DBSCAN-semantics growth from the click),
:mod:`~latte.oneclick.boxfit` (L-shape heading, completion from size priors),
:mod:`~latte.oneclick.window` (the merged / sparse vehicle repair) and
:mod:`~latte.oneclick.policy` (how they make one box), :mod:`~latte.oneclick.proposals`
(a box for every object of a frame); every threshold is a field of
:class:`~latte.oneclick.config.OneClickConfig`, the one config a frame index carries.
"""

from latte.oneclick.boxfit import fit_box, fit_yaw, guess_shape_class
from latte.oneclick.cluster import grow_cluster
from latte.oneclick.config import SIZE_PRIORS, NoObjectError, OneClickConfig
from latte.oneclick.index import FrameIndex
from latte.oneclick.policy import OneClickResult, one_click
from latte.oneclick.proposals import Proposal, ProposalConfig, propose
from latte.oneclick.window import best_window

__all__ = ["SIZE_PRIORS", "FrameIndex", "NoObjectError", "OneClickConfig", "OneClickResult", "Proposal",
           "ProposalConfig", "best_window", "propose",
           "fit_box", "fit_yaw", "grow_cluster", "guess_shape_class", "one_click"]
