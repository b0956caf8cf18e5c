"""NLopt's COBYLA driven from compiled callbacks (no Python in the optimiser's loop).

The PyPI ``nlopt`` wheel exports NLopt's C API from its extension module.  Here that
library is opened with :mod:`ctypes` and handed two numba ``cfunc`` callbacks — the
objective and the inequality constraints of the planner (Fowler & Rogers 2014,
Eqs. 9-11; the yaw-rate constraint, one per rate group or one on the maximum, and
terrain clearance) — so an optimiser attempt runs entirely in C and machine code.
Through the Python wrapper each evaluation pays two Python calls, array conversions and
a cache look-up (6-20 µs, as much as the kernel of a one-curve candidate); here it pays
nothing beyond the kernel.

The callbacks and the planner's Python-wrapper route call the same compiled core
(:func:`foilpath.guidance.cost.point_values` / ``point_constraints``: one kernel
evaluation per distinct point, the best feasible point kept, the absolute stop once a
feasible point misses by less than ``ftol_abs``), so both routes visit the same points
and return the same plan, bit for bit (tested).  The
absolute stop is signalled to NLopt through its ``stopval``: the objective reports
``STOP_SIGNAL`` at such a point, and COBYLA stops with ``NLOPT_STOPVAL_REACHED`` when a
feasible point's objective is below ``stopval`` (NLopt ``cobyla.c``, "check for
minf_max reached by feasible point").

:func:`available` says whether the C API could be bound; the planner falls back to the
Python wrapper when it cannot.
"""

from __future__ import annotations

import ctypes

import numpy as np

from . import cost as K

# ---------------------------------------------------------------- the C API
_LIB = None
_LN_COBYLA = -1  # NLopt's enum value, read from the wrapper at binding time
_BOUND: list[bool] = []
_DBL_P = ctypes.POINTER(ctypes.c_double)


def _bind():
    global _LIB, _LN_COBYLA
    if _BOUND:
        return _BOUND[0]
    try:
        import nlopt

        lib = ctypes.CDLL(nlopt._nlopt.__file__)
        vp, c_d, c_u, c_i = ctypes.c_void_p, ctypes.c_double, ctypes.c_uint, ctypes.c_int
        sigs = {
            "nlopt_create": (vp, [c_i, c_u]),
            "nlopt_destroy": (None, [vp]),
            "nlopt_set_lower_bounds": (c_i, [vp, _DBL_P]),
            "nlopt_set_upper_bounds": (c_i, [vp, _DBL_P]),
            "nlopt_set_initial_step": (c_i, [vp, _DBL_P]),
            "nlopt_set_min_objective": (c_i, [vp, vp, vp]),
            "nlopt_add_inequality_mconstraint": (c_i, [vp, c_u, vp, vp, _DBL_P]),
            "nlopt_set_ftol_rel": (c_i, [vp, c_d]),
            "nlopt_set_maxeval": (c_i, [vp, c_i]),
            "nlopt_set_maxtime": (c_i, [vp, c_d]),
            "nlopt_set_stopval": (c_i, [vp, c_d]),
            "nlopt_optimize": (c_i, [vp, _DBL_P, _DBL_P]),
        }
        for name, (res, args) in sigs.items():
            fn = getattr(lib, name)
            fn.restype = res
            fn.argtypes = args
        _LIB = lib
        _LN_COBYLA = int(nlopt.LN_COBYLA)
        _BOUND.append(True)
    except (ImportError, AttributeError, OSError):
        _BOUND.append(False)
    return _BOUND[0]


def available() -> bool:
    """True when NLopt's C API is bound (the planner then uses :func:`cobyla`)."""
    return _bind()


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DBL_P)


def cobyla(x0: np.ndarray, lb: np.ndarray, ub: np.ndarray, step: np.ndarray, *, nc: int,
           n_per: int, n_fa: int, geo: np.ndarray, scal: np.ndarray, heights: np.ndarray,
           path: np.ndarray, out: np.ndarray, rate_limit: float, ftol_abs: float,
           ftol_rel: float, max_evals: int, max_time_s: float, n_groups: int = 0,
           state: np.ndarray | None = None, con_tol: float = 1e-9,
           work: np.ndarray | None = None):
    """One COBYLA attempt (``LN_COBYLA``) on the planner's cost and constraints.

    Parameters
    ----------
    x0, lb, ub, step : ndarray (nx,)
        Initial point, bounds and initial step of the decision vector (m, rad).
    nc, n_per, n_fa : int
        Curves, samples per curve N and final-approach samples.
    geo, scal, heights, path, out : ndarray
        The packed kernel arguments of :func:`foilpath.guidance.cost.evaluate_packed`
        (C-contiguous float64; ``path`` and ``out`` are written).
    rate_limit : float
        Yaw-rate bound, rad/s (constraint ``max |ψ̇| − rate_limit ≤ 0``).
    ftol_abs : float
        Absolute stop on z_miss of a feasible point, m.
    ftol_rel : float
        NLopt relative cost tolerance.
    max_evals : int
        Evaluation cap (the limit that shapes the result).
    max_time_s : float
        Wall-clock last guard, s.
    n_groups : int
        0: one yaw-rate constraint on the maximum; else one per rate group
        (``out`` then has ``OUT_SIZE + n_groups`` entries, see ``cost.RATE_GROUPS``).
    state : ndarray, optional
        A fresh ``cost.new_state`` array to run the attempt in (read it afterwards for
        the counters); one is made when omitted.  Its rate limit and absolute stop are
        set from ``rate_limit`` and ``ftol_abs``.
    con_tol : float
        NLopt's tolerance on each constraint.
    work : ndarray, optional
        The kernel's scratch (float64, ``cost.work_size(nc, n_per, n_fa)`` entries, zeros
        or reused: it keeps the fine grid's Bernstein weights between attempts); one is
        made when omitted.

    Returns
    -------
    code : int
        NLopt result code (``nlopt.STOPVAL_REACHED`` for the absolute stop).
    evaluations : int
        Distinct points evaluated.
    best_x : ndarray or None
        Best feasible point, None when no point was feasible.
    """
    if not _bind():
        raise RuntimeError("NLopt's C API is not available")
    lib = _LIB
    nx = int(x0.size)
    arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in (geo, scal, heights)]
    # the callbacks index raw memory without bounds checks: check every size here
    for a in (path, out):
        if not (a.flags.c_contiguous and a.dtype == np.float64):
            raise ValueError("path and out must be C-contiguous float64 arrays")
    if nx != 5 * (nc - 1) + 2 or nc < 1:
        raise ValueError(f"x0 has {nx} entries; {nc} curves take {5 * (nc - 1) + 2}")
    if path.shape != (K.path_rows(nc, n_per, n_fa), 5):
        raise ValueError(f"path must have shape ({K.path_rows(nc, n_per, n_fa)}, 5)")
    if arrays[0].shape != (6, 2) or arrays[1].size != K.N_SCAL or arrays[2].ndim != 2:
        raise ValueError("geo must be (6, 2), scal (N_SCAL,), heights 2-D")
    if min(lb.size, ub.size, step.size) != nx:
        raise ValueError("bounds and step must have one entry per variable")
    if state is None:
        st = K.new_state(nx, rate_limit, ftol_abs)
    else:
        st = state
        if (st.shape != (K.state_size(nx),) or st.dtype != np.float64
                or not st.flags.c_contiguous):
            raise ValueError(f"state must be a float64 array of {K.state_size(nx)} entries")
        st[K.ST_RATE_LIMIT], st[K.ST_FTOL_ABS] = rate_limit, ftol_abs
    if work is None:
        work = np.zeros(K.work_size(nc, n_per, n_fa))
    elif (work.shape != (K.work_size(nc, n_per, n_fa),) or work.dtype != np.float64
          or not work.flags.c_contiguous):
        raise ValueError(f"work must be a float64 array of {K.work_size(nc, n_per, n_fa)} "
                         "entries")
    hdr = np.zeros(K.N_HDR, dtype=np.int64)
    hdr[K.I_NC], hdr[K.I_NPER], hdr[K.I_NFA], hdr[K.I_NX] = nc, n_per, n_fa, nx
    hdr[K.I_HROWS], hdr[K.I_HCOLS] = arrays[2].shape
    hdr[K.I_PROWS] = path.shape[0]
    hdr[K.I_NGROUPS] = n_groups
    if out.size < K.OUT_SIZE + n_groups or (n_groups and n_groups != nc * K.RATE_GROUPS):
        raise ValueError(f"n_groups must be 0 or {nc * K.RATE_GROUPS}, with out long enough")
    m = n_groups + 1 if n_groups else 2
    for slot, a in zip((K.I_GEO, K.I_SCAL, K.I_HEIGHTS, K.I_PATH, K.I_OUT, K.I_STATE,
                        K.I_WORK),
                       (arrays[0], arrays[1], arrays[2], path, out, st, work), strict=True):
        hdr[slot] = a.ctypes.data
    x = np.array(x0, dtype=np.float64)
    lo = np.ascontiguousarray(lb, dtype=np.float64)
    hi = np.ascontiguousarray(ub, dtype=np.float64)
    dx = np.ascontiguousarray(step, dtype=np.float64)
    tol = np.full(m, con_tol)
    fval = ctypes.c_double(0.0)
    opt = lib.nlopt_create(_LN_COBYLA, nx)
    if not opt:
        raise MemoryError("nlopt_create failed")
    try:
        lib.nlopt_set_lower_bounds(opt, _ptr(lo))
        lib.nlopt_set_upper_bounds(opt, _ptr(hi))
        lib.nlopt_set_initial_step(opt, _ptr(dx))
        lib.nlopt_set_min_objective(opt, K.objective_cfunc.address, hdr.ctypes.data)
        lib.nlopt_add_inequality_mconstraint(opt, m, K.constraints_cfunc.address, hdr.ctypes.data,
                                             _ptr(tol))
        lib.nlopt_set_ftol_rel(opt, ftol_rel)
        lib.nlopt_set_maxeval(opt, int(max_evals))
        lib.nlopt_set_maxtime(opt, float(max_time_s))
        lib.nlopt_set_stopval(opt, K.STOPVAL)
        code = int(lib.nlopt_optimize(opt, _ptr(x), ctypes.byref(fval)))
    finally:
        lib.nlopt_destroy(opt)
    best = st[K.ST_LAST_X + nx:K.ST_LAST_X + 2 * nx].copy() if st[K.ST_HAVE_BEST] > 0 else None
    # keep every array alive until here (the callbacks hold raw addresses)
    del arrays, hdr, lo, hi, dx, tol
    return code, int(st[K.ST_EVALS]), best
