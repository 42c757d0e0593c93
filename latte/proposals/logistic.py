"""A logistic regression over standardised features, kept as plain arrays (no pickled object).

Both learned scorers use it: the one fitted on the real frames' tuning part and shipped with the
tool (:mod:`latte.proposals.learned`), and the one each project fits on its annotator's verdicts
(:mod:`latte.learning.proposals`).
"""

from __future__ import annotations

import numpy as np

Model = tuple[np.ndarray, np.ndarray, np.ndarray, float]  # mean (F,), scale (F,), coef (F,), intercept


def fit(x: np.ndarray, y: np.ndarray, c: float = 1.0, balanced: bool = True) -> Model:
    """The model of verdicts ``y`` (K,) (0 or 1) from features ``x`` (K, F): scikit-learn's logistic
    regression of inverse regularisation ``c``, each verdict weighed as a whole where ``balanced``."""
    from sklearn.linear_model import LogisticRegression

    mean = x.mean(axis=0)
    scale = np.where(x.std(axis=0) > 1e-9, x.std(axis=0), 1.0)
    model = LogisticRegression(C=c, class_weight="balanced" if balanced else None, max_iter=5000)
    model.fit((x - mean) / scale, y)
    return mean, scale, model.coef_[0].copy(), float(model.intercept_[0])


def predict(model: Model, x: np.ndarray) -> np.ndarray:
    """The probability (K,) of verdict 1 for each row of features ``x`` (K, F)."""
    mean, scale, coef, intercept = model
    z = ((np.atleast_2d(x) - mean) / scale) @ coef + intercept
    return 1.0 / (1.0 + np.exp(-np.clip(z, -30.0, 30.0)))
