"""A one-hidden-layer feed-forward network with tanh units and its analytic Jacobian (METU 2010 §5.3).

``y = W2 tanh(W1 u + b1) + b2`` for inputs ``u`` (n, I), outputs ``y`` (n, O),
H hidden units.  Parameters are packed in one vector
``theta = [W1.ravel(), b1, W2.ravel(), b2]`` of length ``H (I + 1) + O (H + 1)``
for the Levenberg-Marquardt trainer (:mod:`lfdkit.dmp.lm`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MLPParams", "mlp_init", "mlp_forward", "mlp_pack", "mlp_unpack", "mlp_residuals_jacobian", "n_params"]


@dataclass(frozen=True, eq=False)
class MLPParams:
    """Weights of the network: W1 (H, I), b1 (H,), W2 (O, H), b2 (O,)."""

    W1: np.ndarray
    b1: np.ndarray
    W2: np.ndarray
    b2: np.ndarray

    @property
    def shape(self) -> tuple[int, int, int]:
        """(n_inputs I, n_hidden H, n_outputs O)."""
        return self.W1.shape[1], self.W1.shape[0], self.W2.shape[0]


def n_params(n_in: int, n_hidden: int, n_out: int) -> int:
    """Number of weights and biases, ``H (I + 1) + O (H + 1)``."""
    return n_hidden * (n_in + 1) + n_out * (n_hidden + 1)


def mlp_init(n_in: int, n_hidden: int, n_out: int, rng: np.random.Generator) -> MLPParams:
    """Nguyen-Widrow initialisation (the default of Matlab's LM-trained networks).

    Hidden weights get random directions of norm ``0.7 H^(1/I)``, biases spread
    the units' active regions over inputs in [-1, 1]; output weights are small uniform.
    """
    beta = 0.7 * n_hidden ** (1.0 / n_in)
    W1 = rng.uniform(-1.0, 1.0, size=(n_hidden, n_in))
    W1 *= beta / np.linalg.norm(W1, axis=1, keepdims=True)
    b1 = rng.uniform(-beta, beta, size=n_hidden)
    W2 = rng.uniform(-0.5, 0.5, size=(n_out, n_hidden)) / np.sqrt(n_hidden)
    b2 = np.zeros(n_out)
    return MLPParams(W1, b1, W2, b2)


def mlp_pack(p: MLPParams) -> np.ndarray:
    """Parameter vector theta (P,)."""
    return np.concatenate([p.W1.ravel(), p.b1, p.W2.ravel(), p.b2])


def mlp_unpack(theta: np.ndarray, n_in: int, n_hidden: int, n_out: int) -> MLPParams:
    """Inverse of :func:`mlp_pack`."""
    i = 0
    W1 = theta[i : i + n_hidden * n_in].reshape(n_hidden, n_in)
    i += n_hidden * n_in
    b1 = theta[i : i + n_hidden]
    i += n_hidden
    W2 = theta[i : i + n_out * n_hidden].reshape(n_out, n_hidden)
    i += n_out * n_hidden
    b2 = theta[i : i + n_out]
    return MLPParams(W1.copy(), b1.copy(), W2.copy(), b2.copy())


def mlp_forward(p: MLPParams, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outputs Y (n, O) and hidden activations Hh (n, H) for inputs U (n, I)."""
    Hh = np.tanh(U @ p.W1.T + p.b1)
    return Hh @ p.W2.T + p.b2, Hh


def mlp_residuals_jacobian(
    theta: np.ndarray, U: np.ndarray, Y: np.ndarray, n_hidden: int, out: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``r = net(U) - Y`` (flattened sample-major, n*O) and their analytic Jacobian.

    ``d y_o / d W2[o, h] = a_h``, ``d y_o / d b2[o] = 1``,
    ``d y_o / d W1[h, i] = W2[o, h] (1 - a_h^2) u_i``, ``d y_o / d b1[h] = W2[o, h] (1 - a_h^2)``.

    Parameters
    ----------
    theta : (P,) packed parameters; U : (n, I) inputs; Y : (n, O) targets.
    out : optional preallocated (n*O, P) array for the Jacobian.

    Returns
    -------
    r : (n*O,), J : (n*O, P)
    """
    n, n_in = U.shape
    n_out = Y.shape[1]
    H = n_hidden
    p = mlp_unpack(theta, n_in, H, n_out)
    pred, A = mlp_forward(p, U)
    r = (pred - Y).ravel()
    P = theta.shape[0]
    J = np.empty((n * n_out, P)) if out is None else out
    J3 = J.reshape(n, n_out, P)
    dA = 1.0 - A * A  # (n, H)
    i1 = H * n_in
    i2 = i1 + H
    i3 = i2 + n_out * H
    for o in range(n_out):
        g = dA * p.W2[o]  # (n, H): d y_o / d (pre-activation)
        J3[:, o, :i1] = (g[:, :, None] * U[:, None, :]).reshape(n, i1)
        J3[:, o, i1:i2] = g
        J3[:, o, i2:i3] = 0.0
        J3[:, o, i2 + o * H : i2 + (o + 1) * H] = A
        J3[:, o, i3:] = 0.0
        J3[:, o, i3 + o] = 1.0
    return r, J
