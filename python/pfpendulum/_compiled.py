"""Models written in Python and compiled with numba: ``CompiledModel``.

The user writes three plain per-particle functions; numba compiles them, and
pfpendulum wraps each in a loop over a block of particles compiled to a C
callback (a numba ``cfunc``) of a fixed signature. ``BootstrapFilter`` calls
those callbacks from Rust, with the GIL released, over blocks of 2048
particles split across threads (``BootstrapFilter(..., threads=N)``).

The functions (``x``, ``x_prev``, ``params``, ``z``, ``u``, ``y`` and ``out``
are 1-D float64 arrays; ``t`` is the step, an int, 0 at the first
observation):

- ``initial(params, z, u, out)``: writes x_0 into ``out`` (``state_dim``
  values) and returns None;
- ``transition(t, x_prev, params, z, u, out)``: writes x_t into ``out``, given
  x_{t-1} = ``x_prev``, and returns None;
- ``log_likelihood(t, x, y, params)``: returns log p(y_t | x_t = ``x``), a
  float; -inf marks an impossible particle. ``y`` is the row ``ys[t]`` (one
  value when ``ys`` is 1-D).

Every argument but ``out`` is read-only: a function that writes to one (its
parameters, the previous state) does not compile. ``out`` holds NaN when a
call begins, so a component left unwritten is reported, not carried over.

``z`` holds the particle's ``normals`` standard normals and ``u`` its
``uniforms`` uniforms on [0, 1) (``initial_normals`` and
``initial_uniforms`` for the initial draw): the filter draws them from its own
seeded streams, one stream a block of particles and step, so that a run is a
pure function of (model, parameters, seed), bit for bit, whatever the number
of threads. **The functions must not draw random numbers themselves**
(``np.random`` in numba has a generator per thread, seeded from the OS: a
run would depend on the thread that ran each block) **nor keep state between
calls**: build any other noise from ``z`` and ``u`` (a Student-t from normals,
a jump from a uniform and a normal; see the README).

Errors: a function numba cannot compile is a TypeError naming the function,
with numba's message; an exception inside a function during a run (an index
out of bounds, a division by zero) is raised again as it was, with a note
naming the method, the particle and the step; a state that is not finite or
a log-likelihood that is NaN or +inf is a ValueError naming the method, as for
models written in Python. Without numba, building a CompiledModel raises an
ImportError naming the extra, ``pip install 'pfpendulum[numba]'``.

The three functions are compiled with bounds checks, so that an index out
of range is an IndexError, not a write into the filter's memory; an
``@njit`` helper they call keeps its own settings (``boundscheck=True`` on it,
or ``NUMBA_BOUNDSCHECK=1`` in the environment, checks it too). As always with
numba, the values of the globals a function reads are frozen when it is
compiled.

Compiling costs a second or two the first time; the compiled callbacks are
kept for the life of the process, keyed by the three functions (and their
code, defaults and closures), so that a second model over the same functions
(another ``params``: see ``with_params``) compiles nothing.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._core import MAX_NOISE, _CompiledKernel

__all__ = ["CompiledModel"]

_METHODS = ("initial", "transition", "log_likelihood")
_HINT = (
    "initial(params, z, u, out) and transition(t, x_prev, params, z, u, out) write "
    "the state into out and return None; log_likelihood(t, x, y, params) returns a float"
)

# (initial, transition, log_likelihood) -> (the numba dispatchers, the cfuncs).
_CACHE: dict[tuple[Any, ...], tuple[tuple[Any, ...], tuple[Any, ...]]] = {}
_CACHE_LOCK = threading.Lock()


def _numba() -> Any:
    try:
        import numba
    except ImportError as e:
        raise ImportError("CompiledModel needs numba: pip install 'pfpendulum[numba]'") from e
    return numba


def _python_function(fn: Any) -> Any:
    """The plain Python function of ``fn`` (a numba dispatcher's own)."""
    return getattr(fn, "py_func", fn)


def _compile(numba: Any, role: str, fn: Any, signature: Any) -> Any:
    """``fn`` compiled by numba for ``signature``, with bounds checked, or a
    TypeError naming the function and carrying numba's message."""
    try:
        return numba.njit(signature, boundscheck=True)(_python_function(fn))
    except Exception as e:  # numba's errors are several classes
        name = getattr(fn, "__qualname__", repr(fn))
        raise TypeError(
            f"{role}: numba cannot compile {name} with the signature {signature} ({_HINT}): {e}"
        ) from e


def _block_cfuncs(numba: Any, initial: Any, transition: Any, log_likelihood: Any) -> Any:
    """The three block loops over the compiled functions, as cfuncs of the
    core's signatures (``rust/model/compiled.rs``). Each returns 0, or i + 1
    when the call for the block's particle i raised."""
    from numba import carray, types

    i64, f64p = types.int64, types.CPointer(types.float64)

    @numba.cfunc(types.int64(i64, f64p, i64, f64p, i64, f64p, i64, f64p, i64))
    def initial_block(n, x_p, d, par_p, npar, z_p, nz, u_p, nu):
        x = carray(x_p, (n, d))
        par = carray(par_p, (npar,))
        z = carray(z_p, (n, nz))
        u = carray(u_p, (n, nu))
        for i in range(n):
            try:
                initial(par, z[i], u[i], x[i])
            except Exception:
                return i + 1
        return 0

    @numba.cfunc(types.int64(i64, i64, f64p, f64p, i64, f64p, i64, f64p, i64, f64p, i64))
    def transition_block(t, n, xp_p, x_p, d, par_p, npar, z_p, nz, u_p, nu):
        xp = carray(xp_p, (n, d))
        x = carray(x_p, (n, d))
        par = carray(par_p, (npar,))
        z = carray(z_p, (n, nz))
        u = carray(u_p, (n, nu))
        for i in range(n):
            try:
                transition(t, xp[i], par, z[i], u[i], x[i])
            except Exception:
                return i + 1
        return 0

    @numba.cfunc(types.int64(i64, i64, f64p, i64, f64p, i64, f64p, i64, f64p))
    def log_likelihood_block(t, n, x_p, d, y_p, dy, par_p, npar, out_p):
        x = carray(x_p, (n, d))
        y = carray(y_p, (dy,))
        par = carray(par_p, (npar,))
        out = carray(out_p, (n,))
        for i in range(n):
            try:
                out[i] = log_likelihood(t, x[i], y, par)
            except Exception:
                return i + 1
        return 0

    return initial_block, transition_block, log_likelihood_block


def _cache_key(functions: tuple[Any, Any, Any]) -> tuple[Any, ...]:
    """The functions with their code, defaults and closure cells' contents
    (what numba compiles): an edited or rebuilt function compiles afresh."""
    key = []
    for role, fn in zip(_METHODS, functions, strict=True):
        cells = tuple(id(c.cell_contents) for c in (getattr(fn, "__closure__", None) or ()))
        part = (fn, getattr(fn, "__code__", None), getattr(fn, "__defaults__", None), cells)
        try:
            hash(part)
        except TypeError as e:
            raise TypeError(f"{role}: must be a plain function, got an unhashable {e}") from e
        key.append(part)
    return tuple(key)


def _compiled(functions: tuple[Any, Any, Any]) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """The dispatchers and cfuncs of ``functions``, compiled once a process."""
    key = _cache_key(functions)
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            return hit
        numba = _numba()
        from numba import types

        # Inputs read-only (a write to one does not compile), out writable.
        ro = types.Array(types.float64, 1, "C", readonly=True)
        v, i64, f64 = types.float64[::1], types.int64, types.float64
        signatures = (
            types.void(ro, ro, ro, v),
            types.void(i64, ro, ro, ro, ro, v),
            f64(i64, ro, ro, ro),
        )
        dispatchers = tuple(
            _compile(numba, role, fn, sig)
            for role, fn, sig in zip(_METHODS, functions, signatures, strict=True)
        )
        cfuncs = _block_cfuncs(numba, *dispatchers)
        _CACHE[key] = (dispatchers, cfuncs)
        return dispatchers, cfuncs


def _count(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: must be an int, got {type(value).__name__}")
    if not low <= value <= high:
        raise ValueError(f"{name}: must lie in [{low}, {high}], got {value}")
    return int(value)


def _params(value: ArrayLike) -> NDArray[np.float64]:
    if isinstance(value, (str, bytes)) or value is None:
        raise TypeError(f"params: must be a 1-D sequence of floats, got {type(value).__name__}")
    array = np.asarray(value)
    if array.dtype == bool or array.dtype.kind not in "iuf":
        raise TypeError(f"params: must be floats, got dtype {array.dtype}")
    if array.ndim != 1:
        raise ValueError(f"params: must be 1-D, got shape {array.shape}")
    # A copy: the model's parameters are its own, whatever the caller's
    # array does next.
    array = np.array(array, dtype=np.float64, copy=True)
    bad = np.flatnonzero(~np.isfinite(array))
    if bad.size:
        raise ValueError(f"params[{bad[0]}]: must be finite, got {array[bad[0]]}")
    array.setflags(write=False)
    return array


class CompiledModel:
    """A state-space model of three numba-compiled per-particle functions,
    for ``BootstrapFilter`` (see the module for the functions' signatures).

    ``state_dim`` is the state's dimension d; ``params`` a 1-D vector of
    floats handed to every call (a model's parameters, a known input
    sequence); ``normals`` and ``uniforms`` the noise a transition receives a
    particle, ``initial_normals`` and ``initial_uniforms`` (default: the
    same) the initial draw's; ``observation_dim``, when given, the length of
    a row of ``ys`` that ``run`` accepts (None: any).
    """

    def __init__(
        self,
        initial: Callable[..., None],
        transition: Callable[..., None],
        log_likelihood: Callable[..., float],
        *,
        state_dim: int,
        params: ArrayLike = (),
        normals: int = 1,
        uniforms: int = 0,
        initial_normals: int | None = None,
        initial_uniforms: int | None = None,
        observation_dim: int | None = None,
    ) -> None:
        functions = (initial, transition, log_likelihood)
        for role, fn in zip(_METHODS, functions, strict=True):
            if not callable(fn) or isinstance(fn, type):
                raise TypeError(f"{role}: must be a function, got {type(fn).__name__}")
        self._state_dim = _count("state_dim", state_dim, 1, 1 << 20)
        self._params = _params(params)
        self._normals = _count("normals", normals, 0, MAX_NOISE)
        self._uniforms = _count("uniforms", uniforms, 0, MAX_NOISE)
        self._initial_normals = _count(
            "initial_normals", normals if initial_normals is None else initial_normals, 0, MAX_NOISE
        )
        self._initial_uniforms = _count(
            "initial_uniforms",
            uniforms if initial_uniforms is None else initial_uniforms,
            0,
            MAX_NOISE,
        )
        self._observation_dim = (
            None
            if observation_dim is None
            else _count("observation_dim", observation_dim, 1, 1 << 20)
        )
        self._functions = tuple(_python_function(f) for f in functions)
        self._dispatchers, cfuncs = _compiled(self._functions)  # type: ignore[arg-type]
        self._compiled_kernel = _CompiledKernel(
            *cfuncs,
            self._state_dim,
            (self._initial_normals, self._initial_uniforms),
            (self._normals, self._uniforms),
            self._observation_dim or 0,
        )

    @property
    def functions(self) -> tuple[Callable[..., Any], ...]:
        """The three Python functions (initial, transition, log_likelihood)."""
        return self._functions

    @property
    def params(self) -> NDArray[np.float64]:
        """The parameter vector (read-only)."""
        return self._params

    @property
    def state_dim(self) -> int:
        return self._state_dim

    @property
    def observation_dim(self) -> int | None:
        """The row length of ``ys`` that ``run`` accepts (None: any)."""
        return self._observation_dim

    @property
    def noise(self) -> dict[str, int]:
        """The normals and uniforms a particle receives, by call."""
        return {
            "initial_normals": self._initial_normals,
            "initial_uniforms": self._initial_uniforms,
            "normals": self._normals,
            "uniforms": self._uniforms,
        }

    def with_params(self, params: ArrayLike) -> CompiledModel:
        """The same model at other parameters (nothing is compiled again)."""
        return CompiledModel(
            *self._functions,
            state_dim=self._state_dim,
            params=params,
            observation_dim=self._observation_dim,
            **self.noise,
        )

    def _raise_failure(
        self,
        method: str,
        step: int,
        particle: int,
        state: Sequence[float],
        y: Sequence[float],
        normals: Sequence[float],
        uniforms: Sequence[float],
        params: Sequence[float],
    ) -> None:
        """Runs again, from Python, the call that failed in a run (the core
        calls this with its inputs and the parameters the run used), so that
        numba's exception is raised with its message, and a note naming the
        method, particle and step."""
        fn = self._dispatchers[_METHODS.index(method)]
        arrays = (state, y, normals, uniforms, params)
        x, yv, z, u, params = (np.ascontiguousarray(a, dtype=np.float64) for a in arrays)
        out = np.full(self._state_dim, np.nan)
        try:
            if method == "initial":
                fn(params, z, u, out)
            elif method == "transition":
                fn(step, x, params, z, u, out)
            else:
                fn(step, x, yv, params)
        except Exception as e:
            name = getattr(self._functions[_METHODS.index(method)], "__qualname__", "?")
            e.add_note(f"in model.{method} ({name}) for particle {particle} at step {step}")
            raise

    def __reduce__(self) -> tuple[Any, ...]:
        # The functions pickle by reference (module-level functions do;
        # lambdas and local functions do not, and pickle says so).
        return (
            _rebuild,
            (
                self._functions,
                self._state_dim,
                self._params.tolist(),
                self.noise,
                self._observation_dim,
            ),
        )

    def __repr__(self) -> str:
        names = ", ".join(getattr(f, "__qualname__", repr(f)) for f in self._functions)
        params = "[" + ", ".join(_float_repr(v) for v in self._params) + "]"
        noise = ", ".join(f"{k}={v}" for k, v in self.noise.items())
        obs = "" if self._observation_dim is None else f", observation_dim={self._observation_dim}"
        return f"CompiledModel({names}, state_dim={self._state_dim}, params={params}, {noise}{obs})"


def _float_repr(v: float) -> str:
    return repr(float(v)) if math.isfinite(v) else f"float('{v}')"


def _rebuild(
    functions: tuple[Any, Any, Any],
    state_dim: int,
    params: list[float],
    noise: dict[str, int],
    observation_dim: int | None = None,
) -> CompiledModel:
    return CompiledModel(
        *functions, state_dim=state_dim, params=params, observation_dim=observation_dim, **noise
    )
