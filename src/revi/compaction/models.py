"""Compaction of control weights: PCA, a standard autoencoder, and the composable
autoencoder (the paper's Section 4). One interface: `fit(W)`, `encode(W, d) -> Y (F, d)`,
`decode(Y) -> W_hat`, `save`/`load`; learned attributes end in `_`.

The composable AE is the paper's: an MLP encoder and decoder with one ReLU hidden layer
each, an L2 loss, a bottleneck of d_max, and in every training step the latent multiplied
by m_d = [1..1, 0..0] with d drawn at random, so information piles into the first
dimensions and any d <= d_max decodes. Our default keeps PCA's projection as the encoder
and learns a non-linear correction in the decoder (`pca_encoder`);
`ComposableAutoencoder.paper_exact()` is the paper's plain variant.
All models see centred data; `standardise=True` also scales each number (off by default:
on rig data it hurt).
"""

from __future__ import annotations

import io
import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from revi.codec.bounded import load_npz

MODEL_KINDS = ("pca", "ae", "composable")
MODEL_BYTES = 256 << 20  # what a model of unknown size may inflate to (own files)


def model_bytes_limit(dims: int | None) -> int:
    """What a PCA model of an asset of `dims` weights inflates to at most: its mean,
    scale and (dims, dims) components in float64, and 64 KiB of archive headers."""
    return MODEL_BYTES if dims is None else 8 * dims * (dims + 2) + (64 << 10)


D_SAMPLINGS = ("uniform", "log")


@dataclass
class _Scaler:
    mean_: np.ndarray | None = None
    scale_: np.ndarray | None = None

    def fit(self, W: np.ndarray, standardise: bool, metric: np.ndarray | None = None) -> _Scaler:
        """metric: a weight per number, how far a unit of it moves what it drives; the
        numbers are multiplied by it, so distances in the fitted space are distances on
        the asset (a root translation and a finger's rotation count by their effect)."""
        self.mean_ = W.mean(axis=0)
        std = W.std(axis=0)
        # Near-constant numbers (a joint that never moves) keep scale 1: dividing by their
        # tiny spread would blow their noise up to the size of real motion.
        self.scale_ = np.where(std > 1e-3, std, 1.0) if standardise else np.ones(W.shape[1])
        if metric is not None:
            self.scale_ = self.scale_ / metric
        return self

    def forward(self, W: np.ndarray) -> np.ndarray:
        return (W - self.mean_) / self.scale_

    def inverse(self, Z: np.ndarray) -> np.ndarray:
        return Z * self.scale_ + self.mean_


class _Model:
    kind = ""
    d_max: int

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            pickle.dump({"kind": self.kind, "state": self.__getstate__()}, fh)
        return path

    def __getstate__(self):
        return self.__dict__

    def _check_d(self, d: int) -> int:
        if not 1 <= d <= self.d_max:
            raise ValueError(f"d must be within 1..{self.d_max}, got {d}")
        return int(d)


def load_model(path: str | Path):
    with Path(path).open("rb") as fh:
        data = pickle.load(fh)  # our own files only: models are trusted artefacts
    cls = {"pca": PCA, "ae": Autoencoder, "composable": ComposableAutoencoder}[data["kind"]]
    model = cls.__new__(cls)
    model.__dict__.update(data["state"])
    return model


@dataclass
class PCA(_Model):
    """The linear, composable baseline (scikit-learn's PCA on centred data)."""

    d_max: int = 80
    standardise: bool = False
    kind = "pca"
    components_: np.ndarray | None = field(default=None, repr=False)
    scaler_: _Scaler = field(default_factory=_Scaler, repr=False)

    def fit(self, W: np.ndarray, metric: np.ndarray | None = None) -> PCA:
        from sklearn.decomposition import PCA as SkPCA

        Z = self.scaler_.fit(W, self.standardise, metric).forward(W)
        pca = SkPCA(n_components=min(self.d_max, *Z.shape), svd_solver="full").fit(Z)
        self.components_ = pca.components_
        return self

    def encode(self, W: np.ndarray, d: int) -> np.ndarray:
        d = self._check_d(d)
        return self.scaler_.forward(W) @ self.components_[:d].T

    def decode(self, Y: np.ndarray) -> np.ndarray:
        return self.scaler_.inverse(Y @ self.components_[: Y.shape[1]])

    def to_bytes(self) -> bytes:
        """The fitted model as a plain .npz (no pickle): safe to send to a client."""
        buf = io.BytesIO()
        np.savez(
            buf, mean=self.scaler_.mean_, scale=self.scaler_.scale_, components=self.components_
        )
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes, limit: int = MODEL_BYTES) -> PCA:
        """The inverse of `to_bytes`; ValueError when the data is not such a model or
        would inflate past `limit` bytes."""
        z = load_npz(data, limit, "not a PCA model")
        try:
            mean, scale, comps = z["mean"], z["scale"], z["components"]
        except KeyError as err:
            raise ValueError(f"not a PCA model: no {err}") from None
        n = mean.shape[0] if mean.ndim == 1 else -1
        if n < 1 or scale.shape != (n,) or comps.ndim != 2 or comps.shape[1] != n:
            raise ValueError("not a PCA model: inconsistent shapes")
        if not all(np.all(np.isfinite(a)) for a in (mean, scale, comps)):
            raise ValueError("not a PCA model: non-finite values")
        model = cls(d_max=comps.shape[0])
        model.components_ = comps.astype(np.float64)
        model.scaler_ = _Scaler(mean.astype(np.float64), scale.astype(np.float64))
        return model


@dataclass
class Autoencoder(_Model):
    """An MLP autoencoder. The standard one trains at d_max only; `composable=True` masks
    the latent at a random d each step (the paper's composable autoencoder)."""

    d_max: int = 80
    hidden: int = 512
    epochs: int = 200
    batch: int = 256
    lr: float = 1e-3
    seed: int = 0
    standardise: bool = False
    composable: bool = False
    # Ours: the encoder is PCA's projection, fixed, and the decoder is PCA's basis applied
    # to the d coefficients it gets plus an MLP's prediction of the coefficients it does
    # not (d+1 up to the data's rank). The d sent coefficients are exact, so nothing is
    # added to them; with the MLP silent the model is PCA, so training starts from PCA's
    # composable solution. The MLP works on whitened coefficients (each divided by its
    # spread), so a coefficient that moves micrometres is predicted as well as one that
    # moves metres. The paper's variant learns both halves from scratch.
    pca_encoder: bool = False
    # How d is drawn per step: "uniform" in 1..d_max (the paper's), or "log" (uniform in
    # log d: the small d, where the error is large and changes fast, get more steps).
    d_sampling: str = "uniform"
    # Ours: the learning rate decays to zero along a cosine, which lowers the noise floor
    # of the last epochs (the error at large d).
    cosine_lr: bool = False
    kind = "ae"
    state_: dict | None = field(default=None, repr=False)
    scaler_: _Scaler = field(default_factory=_Scaler, repr=False)
    n_: int = 0
    k_: int = 0  # ours: PCA's directions in the decoder's basis

    def _network(self, n: int, basis: tuple | None = None):
        import torch

        torch.manual_seed(self.seed)
        nn = torch.nn
        out = self.k_ if self.pca_encoder else n
        dec = nn.Sequential(
            nn.Linear(self.d_max, self.hidden), nn.ReLU(), nn.Linear(self.hidden, out)
        )
        if not self.pca_encoder:
            enc = nn.Sequential(
                nn.Linear(n, self.hidden), nn.ReLU(), nn.Linear(self.hidden, self.d_max)
            )
            return _encoder(enc, None), _decoder(dec, None, None)
        if basis is None:  # loading: the buffers come from the saved state
            basis = (np.zeros((self.k_, n)), np.ones(self.k_))
        directions, spread = (torch.as_tensor(a, dtype=torch.float32) for a in basis)
        with torch.no_grad():  # the prediction starts silent: the model starts as PCA
            dec[-1].weight.zero_()
            dec[-1].bias.zero_()
        return _encoder(None, directions[: self.d_max]), _decoder(dec, directions, spread)

    def fit(self, W: np.ndarray) -> Autoencoder:
        import torch

        if self.d_sampling not in D_SAMPLINGS:
            raise ValueError(f"d_sampling must be one of {D_SAMPLINGS}, got {self.d_sampling!r}")
        torch.set_num_threads(2)
        Z = torch.as_tensor(self.scaler_.fit(W, self.standardise).forward(W), dtype=torch.float32)
        self.n_ = Z.shape[1]
        basis = _pca_basis(Z.numpy(), self.d_max) if self.pca_encoder else None
        self.k_ = len(basis[0]) if basis else 0
        enc, dec = self._network(self.n_, basis)
        params = list(enc.parameters()) + list(dec.parameters())
        opt = torch.optim.Adam(params, lr=self.lr)
        gen = torch.Generator().manual_seed(self.seed)
        steps_per_epoch = max(1, len(Z) // self.batch)
        total = self.epochs * steps_per_epoch
        # The L2 loss relative to the data's variance: the same minimiser, and the same
        # Adam steps whether the data moves metres or micrometres (Adam's epsilon would
        # otherwise stall training on tiny gradients).
        variance = max(float(torch.mean(Z**2)), 1e-30)
        for step in range(total):
            if step % steps_per_epoch == 0:
                order = torch.randperm(len(Z), generator=gen)
            s = step % steps_per_epoch
            x = Z[order[s * self.batch : (s + 1) * self.batch]]
            d = self.d_max
            if self.composable:  # m_d, with one d drawn per step
                d = self._draw_d(gen)
            if self.cosine_lr:
                for group in opt.param_groups:
                    group["lr"] = self.lr * 0.5 * (1 + np.cos(np.pi * step / total))
            loss = torch.mean((dec(enc(x), d) - x) ** 2) / variance
            opt.zero_grad()
            loss.backward()
            opt.step()
        self.state_ = {"enc": enc.state_dict(), "dec": dec.state_dict()}
        return self

    def _draw_d(self, gen) -> int:
        import torch

        if self.d_sampling == "log":
            u = float(torch.rand((), generator=gen))
            return min(self.d_max, int(np.exp(u * np.log(self.d_max + 1))))
        return int(torch.randint(1, self.d_max + 1, (1,), generator=gen))

    def _nets(self):
        if getattr(self, "_cache", None) is None:
            enc, dec = self._network(self.n_)
            enc.load_state_dict(self.state_["enc"])
            dec.load_state_dict(self.state_["dec"])
            self._cache = (enc.eval(), dec.eval())
        return self._cache

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_cache"}

    def encode(self, W: np.ndarray, d: int) -> np.ndarray:
        import torch

        d = self._check_d(d)
        enc, _ = self._nets()
        with torch.no_grad():
            y = enc(torch.as_tensor(self.scaler_.forward(W), dtype=torch.float32))
        return y[:, :d].numpy().astype(np.float64)

    def decode(self, Y: np.ndarray) -> np.ndarray:
        import torch

        _, dec = self._nets()
        d = self._check_d(Y.shape[1])
        padded = np.zeros((len(Y), self.d_max), np.float32)
        padded[:, :d] = Y
        with torch.no_grad():
            out = dec(torch.as_tensor(padded), d).numpy().astype(np.float64)
        return self.scaler_.inverse(out)


def _pca_basis(Z: np.ndarray, d_max: int) -> tuple[np.ndarray, np.ndarray]:
    """PCA's directions of centred data, as many as have variance above 1e-10 of the total
    (at least d_max, zero rows past the rank), and the spread of each coefficient."""
    from sklearn.decomposition import PCA as SkPCA

    pca = SkPCA(svd_solver="full").fit(Z)
    var = pca.explained_variance_
    floor = 1e-10 * max(float(var.sum()), 1e-30)
    k = max(d_max, int(np.sum(var > floor)))
    directions = np.zeros((k, Z.shape[1]))
    spread = np.full(k, np.sqrt(floor))
    m = min(k, len(var))
    directions[:m] = pca.components_[:m]
    spread[:m] = np.sqrt(np.maximum(var[:m], floor))
    return directions, spread


def _module(forward, **parts):
    """A torch module from its forward function and parts: sub-modules, and tensors kept
    as buffers (saved with the state, never trained). Built on use: torch imports late."""
    import torch

    class Module(torch.nn.Module):
        def __init__(self):
            super().__init__()
            for name, part in parts.items():
                if isinstance(part, torch.nn.Module):
                    self.add_module(name, part)
                elif part is not None:
                    self.register_buffer(name, part)

        def forward(self, *args):
            return forward(self, *args)

    return Module()


def _encoder(mlp, directions):
    """x -> y: the MLP, or (ours) the fixed projection onto PCA's first d_max directions."""
    if directions is None:
        return _module(lambda self, x: self.mlp(x), mlp=mlp)
    return _module(lambda self, x: x @ self.directions.T, directions=directions)


def _decoder(mlp, directions, spread):
    """(y, d) -> w: zero past d (m_d), then the MLP; or (ours) PCA's directions applied to
    the d coefficients and the MLP's prediction of the others, from whitened inputs."""
    import torch

    def masked(y, d):
        return y * (torch.arange(y.shape[1]) < d).float()

    def plain(self, y, d: int):
        return self.mlp(masked(y, d))

    def ours(self, y, d: int):
        y = masked(y, d)
        k = len(self.spread)
        predicted = self.mlp(y / self.spread[: y.shape[1]]) * self.spread
        predicted = predicted * (torch.arange(k) >= d).float()  # the sent ones are exact
        coefficients = torch.nn.functional.pad(y, (0, k - y.shape[1])) + predicted
        return coefficients @ self.directions

    if directions is None:
        return _module(plain, mlp=mlp)
    return _module(ours, mlp=mlp, directions=directions, spread=spread)


class ComposableAutoencoder(Autoencoder):
    """Our default variant: a PCA encoder, a decoder that predicts the coefficients not
    sent (see `pca_encoder`), log-uniform d and a cosine learning rate."""

    kind = "composable"

    def __init__(self, **kwargs):
        defaults = dict(composable=True, pca_encoder=True, cosine_lr=True, d_sampling="log")
        super().__init__(**{**defaults, **kwargs})

    @classmethod
    def paper_exact(cls, **kwargs) -> ComposableAutoencoder:
        """The paper's variant: plain MLPs, trained from scratch at a constant rate."""
        plain = dict(pca_encoder=False, cosine_lr=False, d_sampling="uniform")
        return cls(**{**plain, **kwargs})


def make_model(kind: str, d_max: int = 80, **kwargs):
    """A model by its CLI name; kwargs (epochs, seed) go to the learned ones only."""
    if kind == "pca":
        return PCA(d_max=d_max)
    if kind == "ae":
        return Autoencoder(d_max=d_max, **kwargs)
    if kind == "composable":
        return ComposableAutoencoder(d_max=d_max, **kwargs)
    if kind == "composable-paper":
        return ComposableAutoencoder.paper_exact(d_max=d_max, **kwargs)
    raise ValueError(f"model must be one of {(*MODEL_KINDS, 'composable-paper')}, got {kind!r}")


def mse_curve(model, W: np.ndarray, ds) -> dict[int, float]:
    """Mean squared error of decode(encode(W, d)) against W for each d."""
    return {int(d): float(np.mean((model.decode(model.encode(W, d)) - W) ** 2)) for d in ds}


def held_out_curves(paths, W: np.ndarray) -> dict[str, dict[int, float]]:
    """Fig. 3a: each saved model's held-out MSE at every d = 1..its d_max, by file stem."""
    curves = {}
    for path in paths:
        model = load_model(path)
        curves[Path(path).stem] = mse_curve(model, W, range(1, model.d_max + 1))
    return curves
