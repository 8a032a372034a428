"""The foothold ranking R(f) = W^T x (eq. 6) learned by l1-regularised logistic regression
(section III.C, after Kalakrishnan et al. [3]).

**The reduction.**  In each demonstration the expert picks f_c out of the candidates F.
The ranking should score it above every other reachable candidate f_j:

    W^T x(f_c) > W^T x(f_j)   <=>   W^T (x(f_c) - x(f_j)) > 0.

So each pair gives a binary example: the difference d_j = x(f_c) - x(f_j) labelled 1 (the
first foothold is the better one) and, to make the data set symmetric, -d_j labelled 0.
A linear classifier *without an intercept* on these examples is exactly a ranking
function: its decision value W^T d is the score difference, and by the symmetry of the data
an intercept would be 0 anyway.  With the l1 penalty (LIBLINEAR [26], here scikit-learn's
``LogisticRegression(l1_ratio=1.0, solver="liblinear", fit_intercept=False)``) most
weights come out exactly 0; the templates with zero weight are dropped from the library
(``prune_library``).

``L1PairwiseRanker`` is the classifier (a scikit-learn estimator);
``pairwise_differences`` builds its training set from per-demonstration feature matrices.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import LogisticRegression
from sklearn.utils.multiclass import check_classification_targets
from sklearn.utils.validation import check_is_fitted, validate_data

from footdrake.learning.templates import TemplateLibrary


class L1PairwiseRanker(ClassifierMixin, BaseEstimator):
    """l1-regularised logistic regression without intercept, for pairwise ranking (eq. 6).

    Parameters:
      C: inverse regularisation strength (smaller C, fewer non-zero weights).
      tol: LIBLINEAR's stopping tolerance.
      max_iter: LIBLINEAR's iteration limit.
      random_state: seed of LIBLINEAR's coordinate-descent order (results are
        reproducible for a given seed).

    Learned attributes:
      coef_: (n_features,) W, the ranking weights; R(f) = coef_ @ x(f).
      support_: (n_features,) bool, the non-zero weights (the kept features).
      classes_: the two class labels; the second is "first foothold better".
      n_features_in_: number of features seen in fit.
      n_iter_: LIBLINEAR iterations.
    """

    def __init__(self, C: float = 1.0, tol: float = 1e-4, max_iter: int = 1000,
                 random_state: int | None = 0):
        self.C = C
        self.tol = tol
        self.max_iter = max_iter
        self.random_state = random_state

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        # LIBLINEAR's l1 logistic regression is binary only, and the ranking is binary.
        tags.classifier_tags.multi_class = False
        return tags

    def fit(self, X, y):
        """Fits W on examples X (n, d) with two classes y (e.g. the output of
        ``pairwise_differences``).  Returns self."""
        X, y = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError("L1PairwiseRanker needs samples of 2 classes; the data contain "
                             "only one class")
        if len(self.classes_) > 2:
            raise ValueError("Only binary classification is supported: L1PairwiseRanker needs "
                             f"exactly 2 classes, got {len(self.classes_)}")
        lr = LogisticRegression(C=self.C, l1_ratio=1.0, solver="liblinear", fit_intercept=False,
                                tol=self.tol, max_iter=self.max_iter,
                                random_state=self.random_state)
        lr.fit(X, y)
        self.coef_ = lr.coef_.ravel().copy()
        self.support_ = self.coef_ != 0.0
        self.n_iter_ = int(np.max(lr.n_iter_))
        return self

    def decision_function(self, X) -> np.ndarray:
        """W^T x for each row of X: for a pairwise difference, the score difference."""
        check_is_fitted(self)
        X = validate_data(self, X, dtype=np.float64, reset=False)
        return X @ self.coef_

    def predict(self, X) -> np.ndarray:
        """classes_[1] where W^T x > 0, else classes_[0]."""
        check_is_fitted(self)
        return self.classes_[(self.decision_function(X) > 0).astype(int)]

    def score_footholds(self, X) -> np.ndarray:
        """R(f) = W^T x(f) (eq. 6) for candidate feature rows X (n, d)."""
        return self.decision_function(X)


def pairwise_differences(features: Iterable[np.ndarray], chosen: Sequence[int],
                         reachable: Sequence[np.ndarray] | None = None):
    """The binary data set of the eq. 6 reduction.

    Args:
      features: per demonstration, the (n_i, d) feature matrix of its candidates; any
        iterable (train passes a generator, so that one demonstration's matrix at a time
        is held beside the differences).
      chosen: per demonstration, the index of the expert's candidate.
      reachable: per demonstration, (n_i,) bool; only reachable other candidates make
        pairs (default: all).

    Returns:
      (X, y, groups): X (2P, d) holds the P differences x(f_c) - x(f_j) followed by their
      negatives, y is 1 for the former and 0 for the latter, groups (2P,) the demonstration
      index of each row.
    """
    diffs, groups, d = [], [], 0
    for i, F in enumerate(features):
        F = np.asarray(F, float)
        d = F.shape[1]
        c = int(chosen[i])
        mask = np.ones(len(F), bool) if reachable is None else np.asarray(reachable[i], bool).copy()
        mask[c] = False
        diffs.append(F[c] - F[mask])
        groups.append(np.full(int(mask.sum()), i))
    # X is the largest array of training (2 x pairs x features, gigabytes at a hundred
    # demonstrations): filled in place rather than concatenated from copies.
    P = sum(len(D) for D in diffs)
    X = np.empty((2 * P, d))
    if diffs:
        np.concatenate(diffs, out=X[:P])
    diffs.clear()
    np.negative(X[:P], out=X[P:])
    g = np.concatenate(groups) if groups else np.zeros(0, int)
    y = np.concatenate([np.ones(P, int), np.zeros(P, int)])
    return X, y, np.concatenate([g, g])


def prune_library(library: TemplateLibrary, template_coef: np.ndarray,
                  tol: float = 0.0) -> tuple[TemplateLibrary, dict]:
    """Keeps the templates whose ranking weight is non-zero (|w| > tol).

    ``template_coef`` is the part of W belonging to the library's templates, in
    ``library.names()`` order.  Returns (kept library, report) where the report gives the
    library size before and after pruning, per scale and in total.
    """
    w = np.asarray(template_coef, float).ravel()
    keep = np.abs(w) > tol
    kept = library.subset(keep)
    before, after = library.counts(), kept.counts()
    report = {"before": {**before, "total": len(library)},
              "after": {**after, "total": len(kept)}}
    return kept, report
