"""PyDMD-compatible ``DMD``, ``FbDMD``, ``HankelDMD`` and ``MrDMD``.

Drop-in replacements for PyDMD 2025.8.1's classes of the same names:
``from gearscope import DMD, MrDMD`` instead of ``from pydmd import DMD, MrDMD``.
The SVD, the operator, its eigen-decomposition, the modes and amplitudes,
and the whole multi-resolution level loop run in the Rust core
(``mrdmd::compat``) with the GIL released; these classes hold the results
and compute PyDMD's derived quantities (dynamics, reconstructions, time
windows) from them with numpy, exactly as PyDMD defines them.

DMD (paper section 3.1, Algorithm 1), snapshots ``X = [x_0 … x_{T−1}]``,
``Y = [x_1 … x_T]``, real or complex:

* ``X ≈ U_r Σ_r V_r*`` (``svd_rank``: 0 optimal hard threshold, a float in
  (0, 1) an energy fraction, an ``int`` ≥ 1 a fixed rank, anything else none);
* ``Ã = U_r* Y V_r Σ_r⁻¹``, ``Ã W = W Λ``;
* modes ``Φ = U_r W`` (``exact=False``) or ``Φ = Y V_r Σ_r⁻¹ W`` (``exact=True``);
* amplitudes ``b = argmin ‖Φ b − x_k‖`` (``opt=False``: ``k = 0``; ``opt=k``),
  or the optimal amplitudes over all snapshots (``opt=True``);
* ``x̂(t) = Σ_k φ_k b_k λ_k^{(t − t₀)/Δt − k}``.

mrDMD (paper section 3.2; Kutz, Fu & Brunton 2016): DMD of the whole window,
keep the slow modes ``|ln λ| < 2π · max_cycles / n_bin``, subtract their
reconstruction, halve the window, repeat to ``max_level``. The time-delay
embedding of section 3.3 is ``HankelDMD``.

Not implemented (each raises ``NotImplementedError`` naming it):
``rescale_mode``, ``tikhonov_regularization``, ``fit(X, Y)`` with a separate
``Y``, ``HankelDMD(reconstruction_method=<weights>)``, and ``opt=True``
together with ``tlsq_rank`` and projected modes. Differences from PyDMD:
no condition-number warning on input; the lowered ``max_level`` is a
``UserWarning`` instead of a print; on rank-deficient snapshots the modes
beyond the numerical rank have eigenvalue 0 (``Σ⁺`` instead of PyDMD's
division by rounding-level singular values; the same number of modes except
for the optimal hard threshold, which keeps the numerical rank there); an
all-zero matrix keeps no mode; FbDMD takes numpy's (LAPACK's) SVDs of ``X``
and ``Y``, since PyDMD's result depends on their singular-vector signs, and
its square root is the principal root by eigen-decomposition (scipy's
``sqrtm`` uses the Schur form; they differ only for defective matrices).
Details: docs/python.md, "PyDMD-compatible classes".
"""
import pickle
import warnings
from copy import copy, deepcopy

import numpy as np

from gearscope import _core

__all__ = ["DMD", "FbDMD", "HankelDMD", "MrDMD", "DMDOperator", "BinaryTree"]


# --------------------------------------------------------------------------
# snapshots and options


def _unroll(X):
    """PyDMD's snapshot convention: time along the last axis, space flattened
    (C order); a list is one snapshot per item. Returns (matrix, shape)."""
    if hasattr(X, "ndim"):
        if X.ndim == 1:
            raise ValueError("Expected at least a 2D matrix (space x time).")
        snapshots = X.reshape((-1, X.shape[-1]))
        shape = X.shape[:-1]
    else:
        items = [np.asarray(x) for x in X]
        shapes = {x.shape for x in items}
        if len(shapes) != 1:
            raise ValueError(f"Snapshots must have the same size, found {len(shapes)}.")
        shape = shapes.pop()
        if len(shape) == 0:
            raise ValueError("Expected at least a 2D matrix")
        snapshots = np.moveaxis(np.stack([x.flatten() for x in items]), 0, -1)
    if snapshots.shape[-1] == 1:
        raise ValueError("Received only one time snapshot.")
    return snapshots, shape


def _native(X):
    """The contiguous float64 or complex128 copy the core takes."""
    if np.iscomplexobj(X):
        return np.ascontiguousarray(X, dtype=np.complex128)
    return np.ascontiguousarray(X, dtype=np.float64)


def _rank_words(svd_rank):
    """PyDMD's ``svd_rank`` number in the core's words (``utils._compute_rank``:
    an integer rank only for a Python ``int``; anything not covered is no
    truncation)."""
    if svd_rank == 0:
        return "oht"
    if 0 < svd_rank < 1:
        return f"energy:{float(svd_rank)!r}"
    if svd_rank >= 1 and isinstance(svd_rank, int):
        return f"fixed:{int(svd_rank)}"
    return "full"


def _block_diag(blocks):
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    dtype = np.result_type(*blocks) if blocks else np.float64
    out = np.zeros((rows, cols), dtype=dtype)
    r = c = 0
    for b in blocks:
        out[r : r + b.shape[0], c : c + b.shape[1]] = b
        r += b.shape[0]
        c += b.shape[1]
    return out


class DMDTimeDict(dict):
    """A time window ``{"t0", "tend", "dt"}`` that accepts no other key."""

    def __setitem__(self, key, value):
        if key in ("t0", "tend", "dt"):
            dict.__setitem__(self, key, value)
        else:
            raise KeyError(
                'DMDBase.dmd_time accepts only the following keys: "t0", '
                f'"tend", "dt", {key} is not allowed.'
            )

    def __eq__(self, other):
        if isinstance(other, dict):
            return all(other[k] == self[k] for k in ("t0", "tend", "dt"))
        return False

    __hash__ = None


# --------------------------------------------------------------------------
# the operator


class DMDOperator:
    """The low-rank operator ``Ã = U_r* Y V_r Σ_r⁻¹`` of a fitted DMD and its
    eigen-decomposition ``Ã W = W Λ`` (paper section 3.1, Algorithm 1 steps
    2–3; PyDMD's ``DMDOperator``; computed by the Rust core)."""

    def __init__(self, svd_rank, exact, forward_backward, rescale_mode, sorted_eigs,
                 tikhonov_regularization):
        self._svd_rank = svd_rank
        self._exact = exact
        self._forward_backward = forward_backward
        self._rescale_mode = rescale_mode
        self._sorted_eigs = sorted_eigs
        self._tikhonov_regularization = tikhonov_regularization
        self._norm_X = None

    def _need(self, name):
        if not hasattr(self, name):
            raise ValueError("You need to call fit before")
        return getattr(self, name)

    @property
    def eigenvalues(self):
        """``λ_k``, the eigenvalues of ``Ã``."""
        return self._need("_eigenvalues")

    @property
    def eigenvectors(self):
        """``W``, unit eigenvectors of ``Ã`` by column."""
        return self._need("_eigenvectors")

    @property
    def modes(self):
        """All DMD modes ``Φ`` (before any mode selection)."""
        return self._need("_modes")

    @property
    def Lambda(self):
        """The eigenvalues of the high-dimensional operator (``λ_k``)."""
        return self._need("_Lambda")

    @property
    def as_numpy_array(self):
        """``Ã`` as an ``r × r`` array."""
        if getattr(self, "_Atilde", None) is None:
            raise ValueError("You need to call fit before")
        return self._Atilde

    @property
    def shape(self):
        """Shape of ``Ã``."""
        return self.as_numpy_array.shape

    def __call__(self, coefficients):
        return self._Atilde.dot(coefficients)

    def _options(self, opt, tlsq_rank):
        if self._sorted_eigs not in (False, None, "abs", "real"):
            raise ValueError(f"Invalid value for sorted_eigs: {self._sorted_eigs}")
        if isinstance(opt, bool):
            index = None if opt else 0
        else:
            index = int(opt)
        return (
            _rank_words(self._svd_rank),
            bool(self._exact),
            index,
            int(tlsq_rank),
            bool(self._forward_backward),
            self._sorted_eigs or "",
        )

    def _load(self, fit):
        """Takes the core's results; real data keep numpy's real dtypes where
        numpy's LAPACK would return real arrays (all eigenvalues real)."""
        eigs = fit["eigs"]
        W = fit["eigenvectors"]
        modes = fit["modes"]
        A = fit["operator"]
        real = fit["real"]
        if real and np.all(A.imag == 0):
            A = A.real.copy()
            if np.all(eigs.imag == 0):
                eigs, W, modes = eigs.real.copy(), W.real.copy(), modes.real.copy()
        self._Atilde = A
        self._eigenvalues = eigs
        self._eigenvectors = W
        self._modes = modes
        self._Lambda = eigs
        return real and np.isrealobj(eigs)


# --------------------------------------------------------------------------
# DMD


class DMDBase:
    """Shared results of the PyDMD-compatible DMDs (PyDMD's ``DMDBase``).

    After ``fit``: ``eigs`` (``λ_k``), ``modes`` (``Φ``), ``amplitudes``
    (``b``), ``dynamics`` (``b_k λ_k^{(t−t₀)/Δt − k₀}`` by row),
    ``reconstructed_data`` (``Φ · dynamics``), ``frequency``
    (``Im ln λ / (2π Δt)``), ``growth_rate`` (PyDMD's ``Re λ / Δt``), the
    time windows ``original_time`` and ``dmd_time`` (``t0``, ``tend``,
    ``dt``; change ``dmd_time`` to reconstruct or forecast elsewhere).
    """

    def __init__(self, svd_rank=0, tlsq_rank=0, exact=False, opt=False, rescale_mode=None,
                 forward_backward=False, sorted_eigs=False, tikhonov_regularization=None):
        if rescale_mode is not None:
            raise NotImplementedError(
                "gearscope's DMD does not implement rescale_mode (PyDMD's rescaled "
                "operator); use rescale_mode=None or pydmd.DMD"
            )
        if tikhonov_regularization is not None:
            raise NotImplementedError(
                "gearscope's DMD does not implement tikhonov_regularization; use "
                "tikhonov_regularization=None or pydmd.DMD"
            )
        self._Atilde = DMDOperator(
            svd_rank=svd_rank,
            exact=exact,
            forward_backward=forward_backward,
            rescale_mode=rescale_mode,
            sorted_eigs=sorted_eigs,
            tikhonov_regularization=tikhonov_regularization,
        )
        self._tlsq_rank = tlsq_rank
        self._opt = opt
        self._exact = exact
        self._original_time = None
        self._dmd_time = None
        self._b = None
        self._mask = None
        self._snapshots = None
        self._snapshots_shape = None
        self._snapshots_fn = None

    # -- state ------------------------------------------------------------
    def _reset(self):
        self._b = None
        self._mask = None
        self._snapshots = None
        self._snapshots_shape = None
        self._snapshots_fn = None

    def _load(self, fit, n_snapshots):
        """Stores a core fit (a dict of ``pydmd_fit``)."""
        real = self._Atilde._load(fit)
        b = fit["amplitudes"]
        self._b = b.real.copy() if real else b
        self._n_snapshots = n_snapshots
        self._mask = np.full(len(self._Atilde.eigenvalues), True)
        self._set_initial_time_dictionary({"t0": 0, "tend": n_snapshots - 1, "dt": 1})

    @property
    def fitted(self):
        """Whether ``fit`` has run."""
        return hasattr(self._Atilde, "_modes")

    @property
    def operator(self):
        """The :class:`DMDOperator`."""
        return self._Atilde

    @property
    def snapshots(self):
        """The input data, space flattened (snapshots by column)."""
        if self._snapshots is None and self._snapshots_fn is not None:
            self._snapshots = self._snapshots_fn()
            self._snapshots_fn = None
        return self._snapshots

    @property
    def snapshots_shape(self):
        """The shape of one snapshot before flattening."""
        if self._snapshots is None and self._snapshots_fn is None:
            return None
        return self._snapshots_shape

    # -- modes, selection ---------------------------------------------------
    @property
    def modes(self):
        """The DMD modes ``Φ`` by column (the active ones)."""
        if self.fitted:
            return self._Atilde.modes[:, self._mask]

    @property
    def eigs(self):
        """The eigenvalues ``λ_k`` of ``Ã`` (the active ones)."""
        if self.fitted:
            return np.atleast_1d(self._Atilde.eigenvalues)[self._mask]

    @property
    def amplitudes(self):
        """The amplitudes ``b`` (the active ones)."""
        if self.fitted:
            return np.atleast_1d(self._b)[self._mask]

    @property
    def modes_activation_bitmask(self):
        """Which modes are active (read-only array; assign a new one)."""
        if not self.fitted:
            raise RuntimeError("This DMD instance has not been fitted yet.")
        mask = self._mask.copy()
        mask.flags.writeable = False
        return mask

    @modes_activation_bitmask.setter
    def modes_activation_bitmask(self, value):
        if not self.fitted:
            raise RuntimeError("This DMD instance has not been fitted yet.")
        value = np.array(value)
        if value.dtype != bool:
            raise RuntimeError(f"Unxpected dtype, expected bool, got {value.dtype}.")
        if value.shape != self._mask.shape:
            raise ValueError(f"Expected shape {self._mask.shape}, got {value.shape}")
        self._mask = value.copy()

    def __getitem__(self, key):
        if isinstance(key, (list, np.ndarray)):
            if not all(isinstance(k, int) for k in key):
                raise ValueError(
                    "Invalid argument type, expected a slice, an int, or a list of indexes."
                )
            if len(key) != len(set(key)):
                raise ValueError("Repeated indexes are not supported.")
        elif not isinstance(key, (slice, int)):
            raise ValueError(
                "Invalid argument type, expected a slice, an int, or a list "
                f"of indexes, got {type(key)}"
            )
        sub = np.full(self.modes_activation_bitmask.shape, False)
        sub[key] = True
        shallow = copy(self)
        shallow._mask = sub
        return shallow

    # -- time -----------------------------------------------------------------
    @property
    def original_time(self):
        """``{"t0", "tend", "dt"}`` of the fitted snapshots."""
        if self._original_time is None:
            raise RuntimeError(
                "\n_set_initial_time_dictionary() has not been called, did you call fit()?"
            )
        return self._original_time

    @property
    def dmd_time(self):
        """``{"t0", "tend", "dt"}`` of the reconstruction (default: ``original_time``)."""
        if self._dmd_time is None:
            raise RuntimeError(
                "\n_set_initial_time_dictionary() has not been called, did you call fit()?"
            )
        return self._dmd_time

    @dmd_time.setter
    def dmd_time(self, value):
        self._dmd_time = deepcopy(value)

    def _set_initial_time_dictionary(self, time_dict):
        if not ("t0" in time_dict and "tend" in time_dict and "dt" in time_dict):
            raise ValueError('time_dict must contain the keys "t0", "tend" and "dt".')
        if len(time_dict) > 3:
            raise ValueError('time_dict must contain only the keys "t0", "tend" and "dt".')
        self._original_time = DMDTimeDict(dict(time_dict))
        self._dmd_time = DMDTimeDict(dict(time_dict))

    @property
    def dmd_timesteps(self):
        """``arange(t0, tend + dt, dt)`` of ``dmd_time``."""
        t = self.dmd_time
        return np.arange(t["t0"], t["tend"] + t["dt"], t["dt"])

    @property
    def original_timesteps(self):
        """``arange(t0, tend + dt, dt)`` of ``original_time``."""
        t = self.original_time
        return np.arange(t["t0"], t["tend"] + t["dt"], t["dt"])

    # -- derived quantities ----------------------------------------------------
    def _amplitude_shift(self, tpow):
        """The exponent relative to the snapshot the amplitudes were fitted to."""
        k = 0 if isinstance(self._opt, bool) else self._opt
        if k < 0:
            return tpow - (self._n_snapshots + k)
        return tpow - k

    @property
    def dynamics(self):
        """``b_k λ_k^{(t − t₀)/Δt − k₀}`` for ``t`` in ``dmd_timesteps``, by row."""
        eigs = self.eigs
        temp = np.repeat(eigs[:, None], self.dmd_timesteps.shape[0], axis=1)
        tpow = (self.dmd_timesteps - self.original_time["t0"]) / self.original_time["dt"]
        tpow = self._amplitude_shift(tpow)
        return np.power(temp, tpow) * self.amplitudes[:, None]

    @property
    def reconstructed_data(self):
        """``Φ · dynamics``."""
        return self.modes.dot(self.dynamics)

    @property
    def frequency(self):
        """``Im ln λ / (2π Δt)`` (cycles per unit time)."""
        return np.log(self.eigs).imag / (2 * np.pi * self.original_time["dt"])

    @property
    def growth_rate(self):
        """PyDMD's growth rate ``Re λ / Δt`` (not ``Re ln λ / Δt``)."""
        return self.eigs.real / self.original_time["dt"]

    def predict(self, X):
        """One step ahead: ``Φ Λ Φ⁺ X``."""
        return np.linalg.multi_dot([self.modes, np.diag(self.eigs), np.linalg.pinv(self.modes), X])

    def save(self, fname):
        """Pickles this instance to ``fname``."""
        with open(fname, "wb") as out:
            pickle.dump(self, out, pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def load(fname):
        """Unpickles an instance saved with :meth:`save`."""
        with open(fname, "rb") as inp:
            return pickle.load(inp)

    def fit(self, X):
        raise NotImplementedError(
            f"Subclass must implement abstract method {self.__class__.__name__}.fit"
        )

    def _native_options(self):
        """The core's option tuple for this DMD (``None`` when it has none)."""
        return None


class DMD(DMDBase):
    """Dynamic mode decomposition (paper section 3.1, Algorithm 1), PyDMD's
    ``DMD`` with its arguments. Implemented: ``svd_rank``, ``tlsq_rank``
    (``X ← X V_k V_k*``, ``Y ← Y V_k V_k*`` over the right singular vectors
    of ``[X; Y]``), ``exact``, ``opt`` (``True``: optimal amplitudes
    ``P b = q``, Jovanović et al. 2014; an ``int``: least squares on that
    snapshot), ``forward_backward`` (``Ã = (Ã_f Ã_b⁻¹)^{1/2}``, Dawson et al.
    2016), ``sorted_eigs`` (``'abs'``, ``'real'``). ``rescale_mode`` and
    ``tikhonov_regularization`` raise ``NotImplementedError``.
    """

    def _native_options(self):
        if self._tlsq_rank and self._opt is True and not self._exact:
            # PyDMD's result rests on LAPACK's signs of a recomputed SVD there
            raise NotImplementedError(
                "gearscope's DMD does not implement opt=True with tlsq_rank > 0 and "
                "projected modes (use exact=True)"
            )
        return self._Atilde._options(self._opt, self._tlsq_rank)

    def fit(self, X, Y=None):
        """Fits the DMD to the snapshots ``X`` (time along the last axis);
        returns ``self``."""
        if Y is not None:
            raise NotImplementedError(
                "gearscope's DMD does not implement fit(X, Y) with separate Y snapshots"
            )
        self._reset()
        snapshots, shape = _unroll(X)
        options = self._native_options()
        native = _native(snapshots)
        svds = _lapack_svds(native, self._tlsq_rank) if self._Atilde._forward_backward else None
        fit = _core.pydmd_fit(native, options, svds)
        self._snapshots, self._snapshots_shape = snapshots, shape
        self._load(fit, snapshots.shape[1])
        return self


def _lapack_svds(snapshots, tlsq_rank):
    """numpy's (LAPACK's) thin SVDs ``(σ, U, V)`` of ``X`` and of ``Y`` (after
    TLSQ) for the forward-backward DMD. PyDMD forms ``Ã_f Ã_b⁻¹`` with
    ``Ã_f`` in the basis of ``X``'s singular vectors and ``Ã_b`` in that of
    ``Y``'s, so its eigenvalues depend on the signs (phases) LAPACK gives the
    two sets; on noisy data faer's SVD gives other signs and eigenvalues
    differ by 1e-3 and more. The rest of the fit runs in the core."""
    X, Y = snapshots[:, :-1], snapshots[:, 1:]
    if tlsq_rank:
        # X ← X V_k V_k*, Y ← Y V_k V_k* over the right singular vectors of [X; Y]
        Vh = np.linalg.svd(np.vstack([X, Y]), full_matrices=False)[2]
        Vk = Vh[: min(int(tlsq_rank), Vh.shape[0])]
        P = Vk.conj().T @ Vk
        X, Y = X @ P, Y @ P
    out = []
    for M in (X, Y):
        U, s, Vh = np.linalg.svd(M, full_matrices=False)
        out.append((s, U, Vh.conj().T))
    return tuple(out)


class FbDMD(DMD):
    """Forward-backward DMD (the DMD of paper section 3.1 with the operator
    of Dawson et al. 2016, arXiv:1507.02264, eq. 3.4):
    ``Ã = (Ã_f Ã_b⁻¹)^{1/2}`` with ``Ã_f = U* Y V Σ⁻¹`` from the SVD of ``X``
    and ``Ã_b = Ũ* X Ṽ Σ̃⁻¹`` from the rank-``r`` SVD of ``Y`` (the
    time-reversed pairs), each in the basis of its own SVD as PyDMD computes
    them; both SVDs are numpy's (LAPACK's), so that the result is PyDMD's.
    PyDMD's ``FbDMD`` arguments."""

    def __init__(self, svd_rank=0, tlsq_rank=0, exact=False, opt=False, rescale_mode=None,
                 sorted_eigs=False):
        super().__init__(
            svd_rank=svd_rank,
            tlsq_rank=tlsq_rank,
            exact=exact,
            opt=opt,
            rescale_mode=rescale_mode,
            forward_backward=True,
            sorted_eigs=sorted_eigs,
        )


def _hankel(X, d):
    """PyDMD's pseudo-Hankel matrix: column ``j`` stacks snapshots ``j … j+d−1``."""
    m, n = X.shape
    cols = n - d + 1
    out = np.empty((m * d, cols), dtype=X.dtype)
    for i in range(d):
        out[i * m : (i + 1) * m] = X[:, i : i + cols]
    return out


class HankelDMD(DMDBase):
    """DMD of the time-delay embedding (paper section 3.3; Arbabi & Mezić
    2017): the DMD of the pseudo-Hankel matrix whose column ``j`` stacks
    snapshots ``x_j … x_{j+d−1}``. Reconstructions map back to the original
    snapshots by the first available copy (``reconstruction_method='first'``)
    or the mean of all copies (``'mean'``); a weight array raises
    ``NotImplementedError``. PyDMD's ``HankelDMD`` arguments."""

    def __init__(self, svd_rank=0, tlsq_rank=0, exact=False, opt=False, rescale_mode=None,
                 forward_backward=False, d=1, sorted_eigs=False, reconstruction_method="first",
                 tikhonov_regularization=None):
        super().__init__(
            svd_rank=svd_rank,
            tlsq_rank=tlsq_rank,
            exact=exact,
            opt=opt,
            rescale_mode=rescale_mode,
            sorted_eigs=sorted_eigs,
        )
        if isinstance(reconstruction_method, (list, np.ndarray, tuple)):
            if np.asarray(reconstruction_method).ndim > 1 or len(reconstruction_method) != d:
                raise ValueError("The length of the array of weights must be equal to d")
            raise NotImplementedError(
                "gearscope's HankelDMD does not implement weighted reconstruction_method"
            )
        if reconstruction_method not in ("first", "mean"):
            raise ValueError(f"self._reconstruction_method={reconstruction_method!r} not recognized")
        self._d = d
        self._reconstruction_method = reconstruction_method
        self._sub_dmd = DMD(
            svd_rank=svd_rank,
            tlsq_rank=tlsq_rank,
            exact=exact,
            opt=opt,
            forward_backward=forward_backward,
            sorted_eigs=sorted_eigs,
            tikhonov_regularization=tikhonov_regularization,
        )

    @property
    def d(self):
        """The number of stacked snapshots."""
        return self._d

    @property
    def fitted(self):
        return self._sub_dmd.fitted

    @property
    def operator(self):
        return self._sub_dmd.operator

    @property
    def modes(self):
        return self._sub_dmd.modes

    @property
    def eigs(self):
        return self._sub_dmd.eigs

    @property
    def amplitudes(self):
        return self._sub_dmd.amplitudes

    @property
    def ho_snapshots(self):
        """The time-delay (pseudo-Hankel) data matrix."""
        return self._sub_dmd.snapshots

    @property
    def modes_activation_bitmask(self):
        return self._sub_dmd.modes_activation_bitmask

    @modes_activation_bitmask.setter
    def modes_activation_bitmask(self, value):
        self._sub_dmd.modes_activation_bitmask = value

    def __getitem__(self, key):
        raise ValueError("This operation is not allowed for HankelDMD")

    def _first_occurrence(self, time):
        return max(
            0,
            (time - self.original_time["t0"]) // self.dmd_time["dt"]
            - (self.original_time["t0"] + self._d - 1),
        )

    @property
    def reconstructed_data(self):
        sub = self._sub_dmd
        sub.dmd_time["t0"] = self._first_occurrence(self.dmd_time["t0"])
        sub.dmd_time["tend"] = self._first_occurrence(self.dmd_time["tend"])
        rec = sub.reconstructed_data
        d = self._d
        space = rec.shape[0] // d
        cols = rec.shape[1]
        n_times = cols + d - 1
        if self._reconstruction_method == "first":
            out = np.empty((space, n_times), dtype=rec.dtype)
            for t in range(n_times):
                i = min(t, d - 1)
                out[:, t] = rec[i * space : (i + 1) * space, t - i]
        else:
            total = np.zeros((space, n_times), dtype=rec.dtype)
            count = np.zeros(n_times)
            for i in range(d):
                total[:, i : i + cols] += rec[i * space : (i + 1) * space]
                count[i : i + cols] += 1
            out = total / count
        start = min(
            d - 1,
            int((self.dmd_time["t0"] - self.original_time["t0"]) // self.dmd_time["dt"]),
        )
        return out[:, start : start + len(self.dmd_timesteps)]

    def fit(self, X):
        """Fits the DMD of the ``d``-delay embedding of ``X``; returns ``self``."""
        self._reset()
        snapshots, shape = _unroll(X)
        n = snapshots.shape[-1]
        if n < self._d:
            raise ValueError(
                f"The number of snapshots provided is not enough for d={self._d}.\n"
                "Expected at least d."
            )
        self._sub_dmd.fit(_hankel(snapshots, self._d))
        self._snapshots, self._snapshots_shape = snapshots, shape
        self._n_snapshots = n
        self._set_initial_time_dictionary({"t0": 0, "tend": n - 1, "dt": 1})
        return self


# --------------------------------------------------------------------------
# mrDMD


class BinaryTree:
    """PyDMD's flat binary tree: node ``(level, leaf)`` at ``2^level + leaf − 1``."""

    def __init__(self, depth):
        self.depth = depth
        self.tree = [None] * len(self)

    def __len__(self):
        return 2 ** (self.depth + 1) - 1

    def __getitem__(self, val):
        level, leaf = val
        if level > self.depth:
            raise ValueError(
                f"The level input parameter ({level}) has to be less or equal than "
                f"the max_level ({self.depth}). Remember that the starting index is 0"
            )
        if leaf >= 2**level:
            raise ValueError("Invalid node")
        return self.tree[2**level + leaf - 1]

    def __setitem__(self, val, item):
        level, leaf = val
        self.tree[2**level + leaf - 1] = item

    def __iter__(self):
        return iter(self.tree)

    @property
    def levels(self):
        return range(self.depth + 1)

    def index_leaves(self, level):
        return range(0, 2**level)


class MrDMD(DMDBase):
    """Multi-resolution DMD (paper section 3.2; Kutz, Fu & Brunton, SIAM J.
    Appl. Dyn. Syst. 15(2), 2016), PyDMD's ``MrDMD(dmd, max_level=2,
    max_cycles=1)``.

    ``dmd`` is one DMD (copied into every bin), a list or tuple with one DMD
    per level, or a function ``(level, leaf) -> DMD``. Levels ``0 …
    max_level``; level ``l`` splits the snapshots into ``2^l`` bins like
    ``numpy.array_split``; in each bin the slow modes
    ``|ln λ| < 2π · max_cycles / n_bin`` are kept and their reconstruction
    is subtracted before the next level. ``max_level`` above
    ``int(log2(n/4)) + 1`` is lowered to it (a ``UserWarning``).

    When every bin holds a ``DMD`` or ``FbDMD`` the whole tree is one call
    into the Rust core (bins in parallel); other DMDs (``HankelDMD``,
    subclasses) are fitted bin by bin from Python.
    """

    def __init__(self, dmd, max_level=2, max_cycles=1):
        self.dmd = dmd
        self.max_cycles = max_cycles
        self.max_level = max_level
        self._original_time = None
        self._dmd_time = None
        self._snapshots = None
        self._snapshots_shape = None
        self._snapshots_fn = None
        self._build_tree()

    def _builder(self):
        if callable(self.dmd):
            return self.dmd
        if isinstance(self.dmd, (list, tuple)):
            if len(self.dmd) != self.max_level + 1:
                raise ValueError(
                    f"\nExpected one item per level, got {len(self.dmd)} out of "
                    f"{self.max_level} levels."
                )
            return lambda level, *args: deepcopy(self.dmd[level])
        if isinstance(self.dmd, DMDBase):
            return lambda *args: deepcopy(self.dmd)
        raise TypeError(
            "dmd must be a DMD instance, a list or tuple of DMDs (one per level) "
            f"or a function (level, leaf) -> DMD, got {type(self.dmd)}"
        )

    def _build_tree(self):
        self.dmd_tree = BinaryTree(self.max_level)
        builder = self._builder()
        for level in self.dmd_tree.levels:
            for leaf in self.dmd_tree.index_leaves(level):
                self.dmd_tree[level, leaf] = builder(level, leaf)

    def __iter__(self):
        return iter(self.dmd_tree)

    def enumerate(self):
        """Yields ``(level, leaf, dmd)`` for every bin."""
        for level in self.dmd_tree.levels:
            for leaf in self.dmd_tree.index_leaves(level):
                yield level, leaf, self.dmd_tree[level, leaf]

    @property
    def fitted(self):
        return self._original_time is not None

    @property
    def modes_activation_bitmask(self):
        raise RuntimeError("This feature has not been implemented yet.")

    @modes_activation_bitmask.setter
    def modes_activation_bitmask(self, value):
        raise RuntimeError("This feature has not been implemented yet.")

    def __getitem__(self, key):
        raise RuntimeError("This feature has not been implemented yet.")

    @property
    def operator(self):
        raise RuntimeError("MrDMD has one operator per bin: use dmd_tree[level, leaf].operator")

    @property
    def amplitudes(self):
        """All bins' amplitudes (level by level)."""
        return np.concatenate([dmd.amplitudes for dmd in self])

    @property
    def modes(self):
        """``hstack`` of every level's :meth:`partial_modes`."""
        return np.hstack([self.partial_modes(i) for i in range(self.max_level + 1)])

    @property
    def dynamics(self):
        """``vstack`` of every level's :meth:`partial_dynamics`."""
        return np.vstack([self.partial_dynamics(i) for i in range(self.max_level + 1)])

    @property
    def eigs(self):
        """All bins' slow eigenvalues (level by level)."""
        return np.concatenate([dmd.eigs for dmd in self])

    @property
    def reconstructed_data(self):
        """``Σ_l`` of each level's bins' slow reconstructions side by side."""
        return np.sum(
            np.array(
                [
                    np.hstack(
                        [
                            self.dmd_tree[level, leaf].reconstructed_data
                            for leaf in self.dmd_tree.index_leaves(level)
                        ]
                    )
                    for level in self.dmd_tree.levels
                ]
            ),
            axis=0,
        )

    def _leaves(self, level, node):
        return self.dmd_tree.index_leaves(level) if node is None else [node]

    def partial_modes(self, level, node=None):
        """The slow modes of one level (or one bin of it), by column."""
        return np.hstack([self.dmd_tree[level, leaf].modes for leaf in self._leaves(level, node)])

    def partial_dynamics(self, level, node=None):
        """The dynamics of one level (or bin): block diagonal over its bins."""
        return _block_diag([self.dmd_tree[level, leaf].dynamics for leaf in self._leaves(level, node)])

    def partial_eigs(self, level, node=None):
        """The slow eigenvalues of one level (or bin)."""
        return np.concatenate([self.dmd_tree[level, leaf].eigs for leaf in self._leaves(level, node)])

    def partial_amplitudes(self, level, node=None):
        """The amplitudes of one level's (or bin's) slow modes."""
        return np.concatenate(
            [self.dmd_tree[level, leaf].amplitudes for leaf in self._leaves(level, node)]
        )

    def partial_reconstructed_data(self, level, node=None):
        """``partial_modes · partial_dynamics`` of one level (or bin)."""
        return self.partial_modes(level, node).dot(self.partial_dynamics(level, node))

    def partial_time_interval(self, level, leaf):
        """``{"t0", "tend", "delta"}`` of bin ``(level, leaf)`` on the time axis
        ``[0, n]`` of ``original_time``."""
        if level > self.max_level:
            raise ValueError(
                f"The level input parameter ({level}) has to be less than the "
                f"max_level ({self.max_level}). Remember that the starting index is 0"
            )
        if leaf >= 2**level:
            raise ValueError("Invalid node")
        full = self.original_time["tend"] - self.original_time["t0"]
        period = full / 2**level
        t0 = self.original_time["t0"] + period * leaf
        return {"t0": t0, "tend": t0 + period, "delta": period}

    def time_window_bins(self, t0, tend):
        """``(level, leaf)`` of the bins that overlap ``[t0, tend]``."""
        indexes = []
        for level in self.dmd_tree.levels:
            for leaf in self.dmd_tree.index_leaves(level):
                w = self.partial_time_interval(level, leaf)
                if (
                    w["t0"] <= t0 < w["tend"]
                    or w["t0"] < tend <= w["tend"]
                    or (t0 <= w["t0"] and tend >= w["tend"])
                ):
                    indexes.append((level, leaf))
        return np.unique(indexes, axis=0)

    def _window(self, t0, tend, what):
        return np.concatenate(
            [getattr(self.dmd_tree[tuple(i)], what) for i in self.time_window_bins(t0, tend)]
        )

    def time_window_eigs(self, t0, tend):
        """The slow eigenvalues of the bins overlapping ``[t0, tend]``."""
        return self._window(t0, tend, "eigs")

    def time_window_frequency(self, t0, tend):
        """Their frequencies."""
        return self._window(t0, tend, "frequency")

    def time_window_growth_rate(self, t0, tend):
        """Their growth rates."""
        return self._window(t0, tend, "growth_rate")

    def time_window_amplitudes(self, t0, tend):
        """Their amplitudes."""
        return self._window(t0, tend, "amplitudes")

    def fit(self, X):
        """Fits every bin of every level; returns ``self``."""
        self._snapshots = None
        self._snapshots_fn = None
        snapshots, shape = _unroll(X)
        n = snapshots.shape[1]
        cap = int(np.log(n / 4.0) / np.log(2.0)) + 1
        if self.max_level > cap:
            self.max_level = cap
            self._build_tree()
            warnings.warn(f"Too many levels... Redefining `max_level` to {self.max_level}")
        self._snapshots, self._snapshots_shape = snapshots, shape
        nodes = list(self.dmd_tree)
        # forward-backward bins need numpy's SVDs (_lapack_svds): bin by bin
        if all(type(d) is DMD and not d._Atilde._forward_backward for d in nodes):
            self._fit_native(snapshots, nodes)
        else:
            self._fit_python(snapshots)
        self._set_initial_time_dictionary(dict(t0=0, tend=n, dt=1))
        return self

    def _fit_native(self, snapshots, nodes):
        options = [d._native_options() for d in nodes]
        out = _core.pydmd_mrdmd(_native(snapshots), options, self.max_level, float(self.max_cycles))
        for node, fit in zip(nodes, out["bins"]):
            node._reset()
            node._load(fit, fit["len"])
            mask = np.full(fit["rank"], False)
            mask[fit["slow"]] = True
            node._mask = mask
            node._snapshots_shape = (snapshots.shape[0],)
            node._snapshots_fn = self._bin_data_fn(fit["level"], fit["start"], fit["len"])

    def _bin_data_fn(self, level, start, length):
        """A bin's ``snapshots`` as PyDMD leaves them: its bins hold views of
        the working copy that later levels overwrite, so they read the data
        minus the slow reconstructions of all levels. Computed when asked for."""

        def data():
            X = self._snapshots.copy()
            for above in self.dmd_tree.levels:
                rec = np.hstack(
                    [self.dmd_tree[above, leaf].reconstructed_data for leaf in self.dmd_tree.index_leaves(above)]
                )
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    X -= rec.astype(X.dtype)
            return X[:, start : start + length]

        return data

    def _fit_python(self, snapshots):
        X = snapshots.copy()
        for level in self.dmd_tree.levels:
            for leaf, x in enumerate(np.array_split(X, 2**level, axis=1)):
                dmd = self.dmd_tree[level, leaf]
                dmd.fit(x)
                rho = self.max_cycles / x.shape[1]
                slow = np.abs(np.log(dmd.eigs)) < rho * 2 * np.pi
                if not np.all(slow):
                    dmd.modes_activation_bitmask = np.array(slow, dtype=bool)
            rec = np.hstack(
                [self.dmd_tree[level, leaf].reconstructed_data for leaf in self.dmd_tree.index_leaves(level)]
            )
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                X -= rec.astype(X.dtype)
