"""Whole-frame proposals: a box for every object of a frame, with a class and a score.

:mod:`~latte.proposals.config` (the settings, what a proposal is), :mod:`~latte.proposals.grouping`
(the frame's points grouped into objects), :mod:`~latte.proposals.scoring` (how much a group looks
like its class) and :mod:`~latte.proposals.propose` (camera instances first, then shapes).  Each
box is fitted as one-click fits a cluster (:mod:`latte.oneclick`).
"""

from latte.proposals.config import Proposal, ProposalConfig
from latte.proposals.propose import propose, well_seen

__all__ = ["Proposal", "ProposalConfig", "propose", "well_seen"]
