"""Closed-form ridge regression with the penalty chosen on a validation split, and per-column R^2.

Features are standardised with the fitting set's mean and standard deviation and targets centred, so the
intercept is not penalised. One eigendecomposition serves every candidate penalty: of X^T X (features x features)
when there are fewer features than samples, else of X X^T (samples x samples), the dual form, which gives the same
solution; the patch grid at 112 px has 49 x 192 = 9,408 features for about 1,500 frames, where the primal
eigendecomposition alone takes tens of minutes on one core.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

# Candidate penalties, per fitting sample (lambda = alpha * n), from almost none to very strong.
ALPHAS = tuple(10.0**k for k in range(-4, 4))
STD_FLOOR = 1e-6


def r2_score(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Coefficient of determination per column of (N, K) tensors: 1 - SS_res / SS_tot (SS_tot about the mean)."""
    target = target.double()
    residual = ((target - pred.double()) ** 2).sum(0)
    total = ((target - target.mean(0)) ** 2).sum(0)
    return 1.0 - residual / total.clamp_min(torch.finfo(torch.float64).tiny)


@dataclass
class RidgeProbe:
    """A fitted linear map from standardised features to targets; ``alpha`` is the chosen penalty per sample."""

    mean: torch.Tensor
    std: torch.Tensor
    weight: torch.Tensor
    bias: torch.Tensor
    alpha: float

    def predict(self, features: torch.Tensor) -> torch.Tensor:
        return ((features.double() - self.mean) / self.std) @ self.weight + self.bias


def ridge_solutions(x: torch.Tensor, y: torch.Tensor, alphas: Sequence[float]) -> list[RidgeProbe]:
    """Ridge solutions of standardised ``x`` -> centred ``y`` for each penalty, via one eigendecomposition."""
    x, y = x.double(), y.double()
    mean, std = x.mean(0), x.std(0).clamp_min(STD_FLOOR)
    z = (x - mean) / std
    bias = y.mean(0)
    centred = y - bias
    dual = z.shape[1] > z.shape[0]
    eigvals, eigvecs = torch.linalg.eigh(z @ z.T if dual else z.T @ z)
    projected = eigvecs.T @ (centred if dual else z.T @ centred)
    probes = []
    for alpha in alphas:
        # primal: w = (Z^T Z + l I)^-1 Z^T y; dual: w = Z^T (Z Z^T + l I)^-1 y, the same vector
        coefficients = eigvecs @ (projected / (eigvals + alpha * len(x)).unsqueeze(1))
        weight = z.T @ coefficients if dual else coefficients
        probes.append(RidgeProbe(mean, std, weight, bias, alpha))
    return probes


def fit_ridge(
    x_fit: torch.Tensor,
    y_fit: torch.Tensor,
    x_val: torch.Tensor,
    y_val: torch.Tensor,
    alphas: Sequence[float] = ALPHAS,
) -> RidgeProbe:
    """Pick the penalty with the best mean validation R^2, then refit on fitting and validation data together."""
    if len(x_fit) < 2 or len(x_val) < 2:
        raise ValueError(f"ridge needs at least 2 fitting and 2 validation samples, got {len(x_fit)}, {len(x_val)}")
    if y_fit.ndim != 2 or y_val.ndim != 2:
        raise ValueError(f"targets must be (N, K), got {tuple(y_fit.shape)} and {tuple(y_val.shape)}")
    scores = [r2_score(p.predict(x_val), y_val).mean().item() for p in ridge_solutions(x_fit, y_fit, alphas)]
    best = alphas[max(range(len(alphas)), key=scores.__getitem__)]
    return ridge_solutions(torch.cat([x_fit, x_val]), torch.cat([y_fit, y_val]), [best])[0]
