"""The MPC horizon as one sparse QP, built once and updated in place (thesis-notes §12.1).

Decision vector, in this order (SI units; the scaled vector OSQP sees is below)::

    z = [x(1) … x(Np) | u(0) … u(Nc−1) | ε(1) … ε(Np)],   ε(i) ∈ R^b

States of all stages and the Nc free moves are variables; the dynamics are equality rows,
so a new prediction model changes only the values of the Ad/Bd entries, never the sparsity
pattern. x(0) is the measurement and is eliminated into the first dynamics rows' bounds.
Move blocking: u(i) = u(Nc−1) for i ≥ Nc, so the Bd blocks of the later stages sit in the
columns of u(Nc−1).

Constraint rows, in this order:

* dynamics (Np·n): x(i+1) − Ad_i x(i) − Bd_i u(i) = dd_i  (i = 0 with Ad_0 x(0) on the right);
* inputs (Nc·k): u_min ≤ u(j) ≤ u_max;
* input rates (Nc·r, only inputs with a finite Δu bound): du_min ≤ u(j) − u(j−1) ≤ du_max,
  with u(−1) the input applied last;
* state bounds, two rows per bounded state and stage: x_s(i) + ε_s(i) ≥ lo_s and
  x_s(i) − ε_s(i) ≤ hi_s;
* slacks: 0 ≤ ε_s(i) ≤ cap_s (cap ∞: soft bound, cap 0: hard bound).

One slack per bounded state and stage, in SI units of its state (m, rad): ε_s(i) is the
excess of x_s(i) beyond its bound. Its cost ρ ε_s(i) is the exact L1 penalty: as long as ρ
exceeds the bound's multiplier at that stage, the optimum keeps ε = 0 wherever the bound
can be met, and where it cannot, the excess at one stage buys nothing at the others (a
slack shared over the horizon would let every stage use the worst stage's excess).

Cost (OSQP minimizes ½ zᵀPz + qᵀz, so P holds twice the weights), with W_N the terminal
weight P_N (the DARE solution, thesis (4.37)) or Qy when there is none, and r(i) the target
of stage i (one set point r for all, or a reference previewed over the horizon)::

    Σ_{i=1..Np−1} ‖x(i) − r(i)‖²_Qy + (x(Np) − r(Np))ᵀ W_N (x(Np) − r(Np))
    + Σ_{i=0..Np−1} ‖u(i) − u_t‖²_Ru + Σ_{j=0..Nc−1} ‖u(j) − u(j−1)‖²_Rdu + ρ Σ_{i,s} ε_s(i)

Equilibration. OSQP's own Ruiz scaling is recomputed from scratch on every matrix update
(10 passes, most of the cost of ``update(Ax=...)``), and without any scaling ADMM needs about
seven times the iterations here (the weights span eight decades). So the QP is
equilibrated here, once, on the hover model — the same modified Ruiz iteration OSQP runs —
and the fixed factors are folded into every value written later: OSQP runs with
``scaling=0``. The scaled QP is z̃ = D⁻¹ z, rows E·A·D, cost c·D P D, c·D q.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

RUIZ_PASSES = 15
_SCALE_MIN, _SCALE_MAX = 1e-4, 1e4


@dataclass(frozen=True)
class Layout:
    """Sizes and offsets of the horizon QP.

    Attributes
    ----------
    n, k : int
        States and inputs.
    Np, Nc : int
        Prediction and control horizons (steps), 1 ≤ Nc ≤ Np.
    bounded : tuple of int
        States with bound rows (b of them), in state order.
    rate_inputs : tuple of int
        Inputs with Δu rows (r of them).
    """

    n: int
    k: int
    Np: int
    Nc: int
    bounded: tuple[int, ...]
    rate_inputs: tuple[int, ...]

    @property
    def nb(self) -> int:
        return len(self.bounded)

    @property
    def nr(self) -> int:
        return len(self.rate_inputs)

    # variable offsets
    @property
    def ix(self) -> int:
        return 0

    @property
    def iu(self) -> int:
        return self.Np * self.n

    @property
    def ie(self) -> int:
        return self.iu + self.Nc * self.k

    @property
    def ne(self) -> int:
        return self.Np * self.nb

    @property
    def n_var(self) -> int:
        return self.ie + self.ne

    # row offsets
    @property
    def r_dyn(self) -> int:
        return 0

    @property
    def r_u(self) -> int:
        return self.Np * self.n

    @property
    def r_du(self) -> int:
        return self.r_u + self.Nc * self.k

    @property
    def r_lo(self) -> int:
        return self.r_du + self.Nc * self.nr

    @property
    def r_hi(self) -> int:
        return self.r_lo + self.Np * self.nb

    @property
    def r_eps(self) -> int:
        return self.r_hi + self.Np * self.nb

    @property
    def n_con(self) -> int:
        return self.r_eps + self.ne

    def stage_input(self, i: int) -> int:
        """Index j of the free move that acts at stage i (move blocking)."""
        return min(i, self.Nc - 1)

    def input_multiplicity(self) -> np.ndarray:
        """(Nc,) how many stages each free move is applied for."""
        w = np.ones(self.Nc)
        w[-1] = self.Np - self.Nc + 1
        return w


class HorizonQP:
    """Matrices and vectors of the horizon QP, with index maps for in-place updates.

    Every ``set_*`` method takes SI values and writes the equilibrated numbers in place.

    Parameters
    ----------
    layout : Layout
    Qy : (n,) array
        Diagonal state (output) weight, (w_y / S_x)².
    Ru, Rdu : (k,) arrays
        Diagonal input and input-rate weights, (w_u / S_u)², (w_Δu / S_u)².
    P_N : (n, n) array or None
        Terminal weight (DARE), or None for none.
    slack_weight : float
        ρ: cost per unit (SI) of bound excess, per bounded state and stage.
    Ad_mask : (n, n) bool array, Bd_mask : (n, k) bool array
        Entries of Ad and Bd that can be nonzero: the constraint matrix's pattern. Entries
        outside the masks must stay zero in every model passed to :meth:`set_dynamics`.
    Ad, Bd : arrays (n, n), (n, k)
        The model the equilibration is computed on (the hover model).

    Attributes
    ----------
    P : scipy.sparse.csc_matrix (n_var, n_var), upper triangle
    q : (n_var,) array
    A : scipy.sparse.csc_matrix (n_con, n_var)
    l, u : (n_con,) arrays
        The equilibrated QP, exactly as handed to OSQP.
    D : (n_var,) array, E : (n_con,) array, c : float
        Its equilibration: z = D z̃, rows scaled by E, cost by c.
    """

    def __init__(self, layout: Layout, *, Qy: np.ndarray, Ru: np.ndarray, Rdu: np.ndarray,
                 P_N: np.ndarray | None, slack_weight: float,
                 Ad_mask: np.ndarray, Bd_mask: np.ndarray,
                 Ad: np.ndarray, Bd: np.ndarray) -> None:
        self.layout = L = layout
        self.Qy, self.Ru, self.Rdu = (np.asarray(v, float) for v in (Qy, Ru, Rdu))
        self.P_N = None if P_N is None else np.asarray(P_N, float)
        self.slack_weight = float(slack_weight)
        self.Ad_mask = np.asarray(Ad_mask, bool)
        self.Bd_mask = np.asarray(Bd_mask, bool)
        P_si = self._build_P()
        A_si, pos_Ad, pos_Bd, rows, cols = self._build_A_pattern()
        A_si.data[pos_Ad] = -np.broadcast_to(Ad[self.Ad_mask], pos_Ad.shape)
        A_si.data[pos_Bd] = -np.broadcast_to(Bd[self.Bd_mask], pos_Bd.shape)
        q_fixed = np.zeros(L.n_var)
        q_fixed[L.ie:] = self.slack_weight
        self.D, self.E, self.c = ruiz(P_si, A_si, q_fixed)
        self.P = sp.csc_matrix(sp.diags(self.c * self.D) @ P_si @ sp.diags(self.D))
        self.P.sort_indices()
        self.A = A_si.copy()
        self.A.data *= self.E[rows] * self.D[cols]
        # Factor from an SI value to its equilibrated slot, per Ad/Bd slot.
        self._pos_Ad, self._pos_Bd = pos_Ad, pos_Bd
        self._fac_Ad = -(self.E[rows] * self.D[cols])[pos_Ad]
        self._fac_Bd = -(self.E[rows] * self.D[cols])[pos_Bd]
        self._qscale = self.c * self.D
        self._yscale = self.E / self.c  # y (SI) = E ỹ / c
        self.q = np.zeros(L.n_var)
        self.l = np.zeros(L.n_con)
        self.u = np.zeros(L.n_con)
        # Targets and the model's fixed parts (SI); the set_* methods keep q, l, u in step.
        self.x_ref = np.zeros(L.n)
        self.stage_reference = np.zeros((L.Np, L.n))
        self.u_target = np.zeros(L.k)
        self.u_prev = np.zeros(L.k)
        self.dd = np.zeros((L.Np, L.n))
        self.Ad0 = np.asarray(Ad, float)
        self.x0 = np.zeros(L.n)
        self._q_u0_base = np.zeros(L.k)
        self._du_lo, self._du_hi = np.full(L.nr, -np.inf), np.full(L.nr, np.inf)
        self.q[L.ie:] = self.slack_weight * self._qscale[L.ie:]
        self.set_state_bounds(np.full(L.nb, -np.inf), np.full(L.nb, np.inf))
        self.set_slack_caps(np.full(L.nb, np.inf))
        self.set_input_bounds(np.full(L.k, -np.inf), np.full(L.k, np.inf))
        self.set_rate_bounds(np.full(L.nr, -np.inf), np.full(L.nr, np.inf))
        self._shift_z, self._shift_y = self._shift_maps()
        self._dyn = slice(L.r_dyn, L.r_dyn + L.Np * L.n)
        self._first = slice(L.r_dyn, L.r_dyn + L.n)
        self._E_dyn = self.E[self._dyn].reshape(L.Np, L.n)

    # -- construction ------------------------------------------------------------------
    def _build_P(self) -> sp.csc_matrix:
        L = self.layout
        n, k = L.n, L.k
        rows, cols, vals = [], [], []

        def add(r, c, v):
            r = np.atleast_1d(r)
            rows.append(r), cols.append(np.atleast_1d(c))
            vals.append(np.broadcast_to(np.asarray(v, float), r.shape))

        for i in range(L.Np - (0 if self.P_N is None else 1)):
            idx = L.ix + i * n + np.arange(n)
            add(idx, idx, 2.0 * self.Qy)
        if self.P_N is not None:
            W = 2.0 * self.P_N
            r, c = np.triu_indices(n)
            base = L.ix + (L.Np - 1) * n
            add(base + r, base + c, W[r, c])
        mult = L.input_multiplicity()
        for j in range(L.Nc):
            idx = L.iu + j * k + np.arange(k)
            rate_terms = 1.0 + (1.0 if j < L.Nc - 1 else 0.0)  # Δu(j) and Δu(j+1) touch u(j)
            add(idx, idx, 2.0 * (mult[j] * self.Ru + rate_terms * self.Rdu))
            if j + 1 < L.Nc:
                add(idx, idx + k, -2.0 * self.Rdu)
        P = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(L.n_var, L.n_var)).tocsc()
        P.sort_indices()
        return sp.csc_matrix(P)

    def _build_A_pattern(self):
        """A (SI) with the identity, input and slack entries set and zero Ad/Bd slots;
        the CSC positions of the Ad slots (Np−1, nnz Ad) and Bd slots (Np, nnz Bd); the
        row and column of every CSC entry."""
        L = self.layout
        n, k = L.n, L.k
        rows, cols, vals = [], [], []
        count = 0

        def add(r, c, v) -> np.ndarray:
            nonlocal count
            r, c = np.atleast_1d(r), np.atleast_1d(c)
            rows.append(r), cols.append(c)
            vals.append(np.broadcast_to(np.asarray(v, float), r.shape))
            ids = np.arange(count, count + r.size)
            count += r.size
            return ids

        ar, ac = np.nonzero(self.Ad_mask)
        br, bc = np.nonzero(self.Bd_mask)
        ad_ids = np.zeros((max(L.Np - 1, 0), ar.size), np.int64)
        bd_ids = np.zeros((L.Np, br.size), np.int64)
        for i in range(L.Np):
            r0 = L.r_dyn + i * n
            add(r0 + np.arange(n), L.ix + i * n + np.arange(n), 1.0)
            if i >= 1:
                ad_ids[i - 1] = add(r0 + ar, L.ix + (i - 1) * n + ac, 0.0)
            bd_ids[i] = add(r0 + br, L.iu + L.stage_input(i) * k + bc, 0.0)
        for j in range(L.Nc):
            add(L.r_u + j * k + np.arange(k), L.iu + j * k + np.arange(k), 1.0)
        ri = np.asarray(L.rate_inputs, np.int64)
        for j in range(L.Nc):
            r = L.r_du + j * L.nr + np.arange(L.nr)
            add(r, L.iu + j * k + ri, 1.0)
            if j >= 1:
                add(r, L.iu + (j - 1) * k + ri, -1.0)
        bs = np.asarray(L.bounded, np.int64)
        for i in range(L.Np):
            e = L.ie + i * L.nb + np.arange(L.nb)
            for r_base, sign in ((L.r_lo, 1.0), (L.r_hi, -1.0)):
                r = r_base + i * L.nb + np.arange(L.nb)
                add(r, L.ix + i * n + bs, 1.0)
                add(r, e, sign)
        add(L.r_eps + np.arange(L.ne), L.ie + np.arange(L.ne), 1.0)

        rows, cols = np.concatenate(rows), np.concatenate(cols)
        vals = np.concatenate(vals)
        # Convert with markers so that we learn where every COO entry lands in CSC order
        # (and that no two entries collide: duplicates would be summed).
        marker = np.arange(1, count + 1, dtype=float)
        A = sp.coo_matrix((marker, (rows, cols)), shape=(L.n_con, L.n_var)).tocsc()
        A.sort_indices()
        if A.nnz != count:
            raise AssertionError("horizon QP: duplicate entries in the constraint pattern")
        order = A.data.astype(np.int64) - 1  # CSC position -> COO id
        pos = np.empty(count, np.int64)
        pos[order] = np.arange(count)  # COO id -> CSC position
        A.data = vals[order].copy()
        return sp.csc_matrix(A), pos[ad_ids], pos[bd_ids], rows[order], cols[order]

    def _shift_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Gather indices that move a solution (z, y) one stage forward (warm start)."""
        L = self.layout
        n, k = L.n, L.k

        def shifted(base: int, stages: int, width: int) -> np.ndarray:
            src = np.minimum(np.arange(stages) + 1, stages - 1)
            return (base + src[:, None] * width + np.arange(width)).ravel()

        z = np.concatenate([shifted(L.ix, L.Np, n), shifted(L.iu, L.Nc, k),
                            shifted(L.ie, L.Np, L.nb)])
        y = np.concatenate([shifted(L.r_dyn, L.Np, n), shifted(L.r_u, L.Nc, k),
                            shifted(L.r_du, L.Nc, L.nr), shifted(L.r_lo, L.Np, L.nb),
                            shifted(L.r_hi, L.Np, L.nb), shifted(L.r_eps, L.Np, L.nb)])
        return z.astype(np.int64), y.astype(np.int64)

    # -- updates (cheap, in place) -----------------------------------------------------
    def set_dynamics(self, Ad: np.ndarray, Bd: np.ndarray, dd: np.ndarray) -> None:
        """Write the prediction model (SI) into A's data and the dynamics rows' bounds.

        Parameters
        ----------
        Ad : (n, n) or (Np, n, n) array
        Bd : (n, k) or (Np, n, k) array
        dd : (n,) or (Np, n) array
            One affine model for all stages, or one per stage i = 0 … Np−1
            (x(i+1) = Ad_i x(i) + Bd_i u(i) + dd_i).
        """
        data = self.A.data
        if Ad.ndim == 2:
            data[self._pos_Ad] = Ad[self.Ad_mask] * self._fac_Ad
            data[self._pos_Bd] = Bd[self.Bd_mask] * self._fac_Bd
            self.Ad0 = Ad
        else:
            data[self._pos_Ad] = Ad[1:, self.Ad_mask] * self._fac_Ad
            data[self._pos_Bd] = Bd[:, self.Bd_mask] * self._fac_Bd
            self.Ad0 = Ad[0]
        self.dd[:] = dd
        b = self.dd.copy()
        b[0] += self.Ad0 @ self.x0
        b *= self._E_dyn
        self.l[self._dyn] = b.ravel()
        self.u[self._dyn] = self.l[self._dyn]

    def set_initial_state(self, x0: np.ndarray) -> None:
        """x(0) (n,), SI: moves Ad_0 x(0) + dd_0 into the first dynamics rows."""
        self.x0 = np.asarray(x0, float)
        b = (self.Ad0 @ self.x0 + self.dd[0]) * self._E_dyn[0]
        self.l[self._first] = b
        self.u[self._first] = b

    def set_previous_input(self, u_prev: np.ndarray) -> None:
        """u(−1) (k,), SI, the input applied last: enters the first Δu cost and Δu rows."""
        L = self.layout
        self.u_prev = np.asarray(u_prev, float)
        r0 = slice(L.iu, L.iu + L.k)
        self.q[r0] = (self._q_u0_base - 2.0 * self.Rdu * self.u_prev) * self._qscale[r0]
        if L.nr:
            up = self.u_prev[list(L.rate_inputs)]
            r = slice(L.r_du, L.r_du + L.nr)
            self.l[r] = (up + self._du_lo) * self.E[r]
            self.u[r] = (up + self._du_hi) * self.E[r]

    def set_reference(self, x_ref: np.ndarray) -> None:
        """State set point r (n,), or one target per stage r(1) … r(Np) (Np, n), SI.

        Row i of a per-stage reference is the target of x(i + 1) (a reference previewed
        over the horizon); the last row is weighted with W_N like a set point. Afterwards
        ``x_ref`` (n,) is the set point or the first stage's target and ``stage_reference``
        (Np, n) holds every stage's.
        """
        L = self.layout
        r = np.asarray(x_ref, float)
        if r.ndim == 1:
            self.x_ref = r
            self.stage_reference = np.broadcast_to(r, (L.Np, L.n))
            g = np.tile(-2.0 * self.Qy * r, L.Np)
            last = r
        else:
            if r.shape != (L.Np, L.n):
                raise ValueError(f"a per-stage reference has shape ({L.Np}, {L.n}), got "
                                 f"{r.shape}")
            self.x_ref, self.stage_reference = r[0].copy(), r.copy()
            g = (-2.0 * self.Qy * r).ravel()
            last = r[-1]
        if self.P_N is not None:
            g[(L.Np - 1) * L.n:] = -2.0 * self.P_N @ last
        self.q[L.ix:L.iu] = g * self._qscale[L.ix:L.iu]

    def set_input_target(self, u_target: np.ndarray) -> None:
        """u_t (k,), SI: the input the input weight pulls towards."""
        L = self.layout
        self.u_target = np.asarray(u_target, float)
        g = -2.0 * L.input_multiplicity()[:, None] * self.Ru * self.u_target
        self.q[L.iu:L.ie] = g.ravel() * self._qscale[L.iu:L.ie]
        self._q_u0_base = g[0].copy()
        self.set_previous_input(self.u_prev)

    def set_input_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """u_min, u_max (k,), SI, hard."""
        L = self.layout
        r = slice(L.r_u, L.r_du)
        self.l[r] = np.tile(np.asarray(lo, float), L.Nc) * self.E[r]
        self.u[r] = np.tile(np.asarray(hi, float), L.Nc) * self.E[r]

    def set_rate_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """du_min, du_max (r,) per sample for the rate-limited inputs, SI, hard."""
        L = self.layout
        self._du_lo, self._du_hi = np.asarray(lo, float), np.asarray(hi, float)
        r = slice(L.r_du, L.r_lo)
        self.l[r] = np.tile(self._du_lo, L.Nc) * self.E[r]
        self.u[r] = np.tile(self._du_hi, L.Nc) * self.E[r]
        self.set_previous_input(self.u_prev)

    def set_state_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Bounds (b,) of the bounded states, SI, for stages 1 … Np."""
        L = self.layout
        self.state_lo, self.state_hi = np.asarray(lo, float), np.asarray(hi, float)
        self.l[L.r_lo:L.r_hi] = np.tile(self.state_lo, L.Np) * self.E[L.r_lo:L.r_hi]
        self.u[L.r_lo:L.r_hi] = np.inf
        self.l[L.r_hi:L.r_eps] = -np.inf
        self.u[L.r_hi:L.r_eps] = np.tile(self.state_hi, L.Np) * self.E[L.r_hi:L.r_eps]

    def set_slack_caps(self, caps: np.ndarray) -> None:
        """Upper bounds (b,) of the slacks: ∞ makes a state's bounds soft, 0 hard."""
        L = self.layout
        self.l[L.r_eps:] = 0.0
        self.u[L.r_eps:] = np.tile(np.asarray(caps, float), L.Np) * self.E[L.r_eps:]

    # -- solutions ---------------------------------------------------------------------
    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X (Np, n), U (Nc, k), excess (Np, b)), all SI, from an OSQP solution (n_var,).

        ``excess[i, s]`` is the slack of bounded state s at stage i + 1."""
        L = self.layout
        s = z * self.D
        return (s[L.ix:L.iu].reshape(L.Np, L.n), s[L.iu:L.ie].reshape(L.Nc, L.k),
                s[L.ie:].reshape(L.Np, L.nb))

    def shift(self, z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """An OSQP primal (n_var,) and dual (n_con,) solution moved one stage ahead.

        The shift is done on the SI values: the equilibration differs from stage to stage.
        """
        D, Y = self.D, self._yscale
        return (z * D)[self._shift_z] / D, (y * Y)[self._shift_y] / Y

    def initial_guess(self, x0: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A cold start (z̃, ỹ): the state held at x0 (n,), the input at u (k,), SI; no
        slack, zero duals. Far better than OSQP's zeros (position 0 is fine, but zero thrust
        and a horizontal appendage are not)."""
        L = self.layout
        z = np.concatenate([np.tile(np.asarray(x0, float), L.Np),
                            np.tile(np.asarray(u, float), L.Nc), np.zeros(L.ne)])
        return z / self.D, np.zeros(L.n_con)

    def matrices(self) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray]:
        """Copies of (P, q, A, l, u) as they stand (equilibrated, as OSQP has them)."""
        return self.P.copy(), self.q.copy(), self.A.copy(), self.l.copy(), self.u.copy()


def ruiz(P: sp.csc_matrix, A: sp.csc_matrix, q: np.ndarray | None = None,
         passes: int = RUIZ_PASSES) -> tuple[np.ndarray, np.ndarray, float]:
    """Modified Ruiz equilibration of the KKT matrix [[P, Aᵀ], [A, 0]] and a cost factor.

    The iteration of OSQP's ``scale_data``: each pass divides every column of the KKT
    matrix by the square root of its ∞-norm (factors clipped to [1e-4, 1e4]), then
    normalizes the cost by the larger of the mean column ∞-norm of P and ‖q‖∞.

    Parameters
    ----------
    P : (n, n) upper triangle, A : (m, n)
    q : (n,) array, optional
        The part of the linear cost that is fixed (the slack penalties). Leaving it out
        of the cost normalization, as the first version did, left the L1 penalties
        thousands of times larger than the rest of the scaled cost: OSQP then needed
        thousands of iterations whenever a soft bound was active at the start.

    Returns
    -------
    D : (n,) array, E : (m,) array, c : float
        Scaled problem: c·D P D, c·D q, E A D.
    """
    Pf = sp.csc_matrix(P + sp.triu(P, 1).T)
    A = sp.csc_matrix(A)
    n, m = Pf.shape[0], A.shape[0]
    D, E, c = np.ones(n), np.ones(m), 1.0
    q = np.zeros(n) if q is None else np.asarray(q, float).copy()

    def colmax(M: sp.spmatrix, axis: int, size: int) -> np.ndarray:
        out = abs(M).max(axis=axis).toarray().ravel() if M.nnz else np.zeros(size)
        return out

    def limit(v: np.ndarray) -> np.ndarray:
        v = np.where(v < _SCALE_MIN, 1.0, v)
        return np.minimum(v, _SCALE_MAX)

    for _ in range(passes):
        col = np.maximum(colmax(Pf, 0, n), colmax(A, 0, n))
        row = colmax(A, 1, m)
        d = 1.0 / np.sqrt(limit(col))
        e = 1.0 / np.sqrt(limit(row))
        Pf = sp.diags(d) @ Pf @ sp.diags(d)
        A = sp.diags(e) @ A @ sp.diags(d)
        q *= d
        D *= d
        E *= e
        cost = max(float(colmax(Pf, 0, n).mean()), float(limit(np.array([np.abs(q).max()]))[0]))
        gamma = 1.0 / float(limit(np.array([cost]))[0])
        Pf = Pf * gamma
        q *= gamma
        c *= gamma
    return D, E, c


def reachability(A_pattern: np.ndarray) -> np.ndarray:
    """Boolean (n, n): entries of e^{A t} that can be nonzero given A's nonzero pattern."""
    n = A_pattern.shape[0]
    R = np.eye(n, dtype=bool) | A_pattern.astype(bool)
    while True:
        R2 = (R.astype(np.int64) @ R.astype(np.int64)) > 0
        if (R2 == R).all():
            return R
        R = R2
