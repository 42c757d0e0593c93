"""What the tool learns from the annotator's own work in a project (its annotations folder)."""

from latte.learning.priors import MIN_OBJECTS, LearnedPrior, PriorLearner, learn_priors, measurements

__all__ = ["MIN_OBJECTS", "LearnedPrior", "PriorLearner", "learn_priors", "measurements"]
