"""Gradient-free alignment: whiten the test features with their running moments, colour them with the training
frames' (CORAL's transform, applied to the features instead of learnt into the encoder).

z -> Sigma_train^{1/2} Sigma_test^{-1/2} (z - mu_test) + mu_train, with symmetric matrix roots. The test moments are
running estimates over the frames observed since :meth:`Recolor.reset`, shrunk toward the training moments for the
first frames: the training moments count as ``prior_frames`` frames,

    mu_test = (n m + k mu_train) / (n + k),    Sigma_test = (S + k Sigma_train) / (n + k - 1),

with n frames observed, m their mean, S their scatter about m and k = ``prior_frames``. At n = 0 the map is the
identity; as n grows past k it tends to the frames' own moments, onto which it maps them exactly (k = 0 and n > D:
a batch comes out with the training mean and covariance, up to the eigenvalue floor).

``diagonal=True`` keeps only the variances (z -> sigma_train / sigma_test * (z - mu_test) + mu_train, per feature,
as AdaBN re-standardises): D numbers to estimate instead of D (D + 1) / 2, for test frames too few or too alike
(one round of episodes from one start pose) to estimate a 192 x 192 covariance well.
"""

from __future__ import annotations

import torch

from ttt_mc.align.moments import FeatureMoments

EIGENVALUE_FLOOR = 1e-6  # of the largest eigenvalue: directions the features hardly vary in are not blown up


def symmetric_power(matrix: torch.Tensor, power: float) -> torch.Tensor:
    """``matrix ** power`` of a symmetric positive semi-definite (D, D) matrix, its eigenvalues floored at
    :data:`EIGENVALUE_FLOOR` x the largest."""
    values, vectors = torch.linalg.eigh((matrix + matrix.T) / 2)
    values = values.clamp(min=EIGENVALUE_FLOOR * max(float(values.max()), 0.0) + torch.finfo(values.dtype).tiny)
    return (vectors * values.pow(power)) @ vectors.T


def diagonal_power(matrix: torch.Tensor, power: float) -> torch.Tensor:
    """The diagonal matrix of ``matrix``'s diagonal ** ``power``, floored as :func:`symmetric_power` floors."""
    values = matrix.diagonal()
    values = values.clamp(min=EIGENVALUE_FLOOR * max(float(values.max()), 0.0) + torch.finfo(values.dtype).tiny)
    return torch.diag(values.pow(power))


class Recolor:
    """The re-colouring of features (N, D) toward ``train``'s moments, with running test moments (module doc)."""

    def __init__(self, train: FeatureMoments, prior_frames: int, diagonal: bool = False) -> None:
        if isinstance(prior_frames, bool) or not isinstance(prior_frames, int) or prior_frames < 0:
            raise ValueError(f"prior_frames must be an integer >= 0, got {prior_frames!r}")
        self.train, self.prior_frames = train, prior_frames
        self._power = diagonal_power if diagonal else symmetric_power
        self.train_root = self._power(train.cov, 0.5)
        self.reset()

    def reset(self) -> None:
        """Forget the observed frames: the map is the identity again."""
        d = self.train.dim
        self.frames, self.total = 0, torch.zeros(d, dtype=torch.float64)
        self.outer = torch.zeros(d, d, dtype=torch.float64)
        self._map: tuple[torch.Tensor, torch.Tensor] | None = None

    def observe(self, features: torch.Tensor) -> None:
        """Add features (N, D) to the running test moments."""
        if features.dim() != 2 or features.shape[1] != self.train.dim:
            raise ValueError(f"expected features (N, {self.train.dim}), got {tuple(features.shape)}")
        z = features.detach().double().cpu()
        self.frames += len(z)
        self.total += z.sum(0)
        self.outer += z.T @ z
        self._map = None

    def test_moments(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """The running (mean (D,), covariance (D, D)) with the shrinkage of the module doc; None before two frames
        (the prior's included)."""
        n, k = self.frames, self.prior_frames
        if n + k < 2 or n == 0:
            return None
        mean_n = self.total / n
        scatter = self.outer - n * torch.outer(mean_n, mean_n)
        mean = (n * mean_n + k * self.train.mean) / (n + k)
        return mean, (scatter + k * self.train.cov) / (n + k - 1)

    def matrix_and_shift(self) -> tuple[torch.Tensor, torch.Tensor] | None:
        """(A (D, D), mu_test): z -> (z - mu_test) A^T + mu_train; None while the map is the identity."""
        if self._map is None:
            moments = self.test_moments()
            if moments is None:
                return None
            mean, cov = moments
            self._map = (self.train_root @ self._power(cov, -0.5), mean)
        return self._map

    def __call__(self, features: torch.Tensor) -> torch.Tensor:
        """Re-coloured features (N, D), in the input's dtype and device."""
        found = self.matrix_and_shift()
        if found is None:
            return features
        matrix, mean = found
        mapped = (features.double().cpu() - mean) @ matrix.T + self.train.mean
        return mapped.to(features.dtype).to(features.device)
