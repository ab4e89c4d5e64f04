"""The MPC horizon as one sparse QP, built once and updated in place (spec §12.1).

Decision vector (OSQP's x), in this order::

    z = [x(1) … x(Np) | u(0) … u(Nc−1) | ε_1 … ε_b]

States of all stages and the Nc free moves are variables; the dynamics are equality rows,
so that a new prediction model changes only the values of the Ad/Bd entries, never the
sparsity pattern. x(0) is the measurement and is eliminated into the first dynamics row's
bounds. Move blocking: u(i) = u(Nc−1) for i ≥ Nc, so the Bd blocks of the later stages sit
in the column of u(Nc−1).

Constraint rows, in this order:

* dynamics (Np·n): x(i+1) − Ad_i x(i) − Bd_i u(i) = dd_i  (i = 0 with Ad_0 x(0) on the right);
* inputs (Nc·k): u_min ≤ u(j) ≤ u_max;
* input rates (Nc·r, only inputs with a finite Δu bound): du_min ≤ u(j) − u(j−1) ≤ du_max,
  with u(−1) the input applied last;
* state bounds, two rows per bounded state and stage: x_s(i) + S_s ε_s ≥ lo_s and
  x_s(i) − S_s ε_s ≤ hi_s;
* slacks: 0 ≤ ε_s ≤ cap_s (cap ∞: soft bound, cap 0: hard bound).

One slack per bounded state serves the whole horizon (the toolbox's equal-concern
relaxation, per state); it is in units of the state's scale S_s, so ε_s S_s is the
violation in SI. Its cost ρ (ε² + ε) is an exact penalty: the linear part keeps ε = 0
whenever the bound can be met.

Cost (OSQP minimizes ½ zᵀPz + qᵀz, so P holds twice the weights)::

    Σ_{i=1..Np} ‖x(i) − r‖²_Qy + (x(Np) − r)ᵀ P_N (x(Np) − r)
    + Σ_{i=0..Np−1} ‖u(i) − u_t‖²_Ru + Σ_{j=0..Nc−1} ‖u(j) − u(j−1)‖²_Rdu + ρ Σ (ε_s² + ε_s)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp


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
    def n_var(self) -> int:
        return self.ie + self.nb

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
        return self.r_eps + self.nb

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

    Parameters
    ----------
    layout : Layout
    Qy : (n,) array
        Diagonal state (output) weight, (w_y / S_x)².
    Ru, Rdu : (k,) arrays
        Diagonal input and input-rate weights, (w_u / S_u)², (w_Δu / S_u)².
    P_N : (n, n) array or None
        Terminal weight (DARE), or None for none.
    slack_scale : (b,) array
        S_s of each bounded state: ε_s = 1 relaxes its bounds by S_s (SI).
    slack_weight : float
        ρ of the exact penalty ρ (ε² + ε).
    Ad_mask : (n, n) bool array, Bd_mask : (n, k) bool array
        Entries of Ad and Bd that can be nonzero: the A-matrix pattern. Entries outside
        the masks must stay zero in every model passed to :meth:`set_dynamics`.

    Attributes
    ----------
    P : scipy.sparse.csc_matrix (n_var, n_var), upper triangle
    q : (n_var,) array
    A : scipy.sparse.csc_matrix (n_con, n_var)
    l, u : (n_con,) arrays
    """

    def __init__(self, layout: Layout, *, Qy: np.ndarray, Ru: np.ndarray, Rdu: np.ndarray,
                 P_N: np.ndarray | None, slack_scale: np.ndarray, slack_weight: float,
                 Ad_mask: np.ndarray, Bd_mask: np.ndarray) -> None:
        self.layout = L = layout
        self.Qy, self.Ru, self.Rdu = (np.asarray(v, float) for v in (Qy, Ru, Rdu))
        self.P_N = None if P_N is None else np.asarray(P_N, float)
        self.slack_scale = np.asarray(slack_scale, float)
        self.slack_weight = float(slack_weight)
        self.Ad_mask = np.asarray(Ad_mask, bool)
        self.Bd_mask = np.asarray(Bd_mask, bool)
        self.P = self._build_P()
        self.A, self._pos_Ad, self._pos_Bd = self._build_A_pattern()
        self.q = np.zeros(L.n_var)
        self.l = np.zeros(L.n_con)
        self.u = np.zeros(L.n_con)
        # Bounds and targets, in SI; set_* methods keep l, u, q consistent with them.
        self.x_ref = np.zeros(L.n)
        self.u_target = np.zeros(L.k)
        self.u_prev = np.zeros(L.k)
        self.dd = np.zeros((L.Np, L.n))
        self.Ad0 = np.eye(L.n)
        self.x0 = np.zeros(L.n)
        self._q_u0_base = np.zeros(L.k)
        self._du_lo, self._du_hi = np.full(L.nr, -np.inf), np.full(L.nr, np.inf)
        self.q[L.ie:] = self.slack_weight
        self.set_state_bounds(np.full(L.nb, -np.inf), np.full(L.nb, np.inf))
        self.set_slack_caps(np.full(L.nb, np.inf))
        self.set_input_bounds(np.full(L.k, -np.inf), np.full(L.k, np.inf))
        self.set_rate_bounds(np.full(L.nr, -np.inf), np.full(L.nr, np.inf))
        self._shift_z, self._shift_y = self._shift_maps()

    # -- construction ------------------------------------------------------------------
    def _build_P(self) -> sp.csc_matrix:
        L = self.layout
        n, k = L.n, L.k
        rows, cols, vals = [], [], []

        def add(r, c, v):
            rows.append(np.atleast_1d(r)), cols.append(np.atleast_1d(c))
            vals.append(np.broadcast_to(np.asarray(v, float), np.atleast_1d(r).shape))

        for i in range(L.Np - (0 if self.P_N is None else 1)):
            idx = L.ix + i * n + np.arange(n)
            add(idx, idx, 2.0 * self.Qy)
        if self.P_N is not None:
            W = 2.0 * (np.diag(self.Qy) + self.P_N)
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
        e = L.ie + np.arange(L.nb)
        add(e, e, 2.0 * self.slack_weight)
        P = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(L.n_var, L.n_var)).tocsc()
        P.sort_indices()
        return sp.csc_matrix(P)

    def _build_A_pattern(self):
        """A with the identity, input, slack entries set and Ad/Bd slots (zero for now)."""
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
        ad_ids = np.zeros((max(L.Np - 1, 0), ar.size), int)
        bd_ids = np.zeros((L.Np, br.size), int)
        for i in range(L.Np):
            r0 = L.r_dyn + i * n
            add(r0 + np.arange(n), L.ix + i * n + np.arange(n), 1.0)
            if i >= 1:
                ad_ids[i - 1] = add(r0 + ar, L.ix + (i - 1) * n + ac, 0.0)
            bd_ids[i] = add(r0 + br, L.iu + L.stage_input(i) * k + bc, 0.0)
        for j in range(L.Nc):
            add(L.r_u + j * k + np.arange(k), L.iu + j * k + np.arange(k), 1.0)
        ri = np.asarray(L.rate_inputs, int)
        for j in range(L.Nc):
            r = L.r_du + j * L.nr + np.arange(L.nr)
            add(r, L.iu + j * k + ri, 1.0)
            if j >= 1:
                add(r, L.iu + (j - 1) * k + ri, -1.0)
        bs = np.asarray(L.bounded, int)
        e = L.ie + np.arange(L.nb)
        for i in range(L.Np):
            for r_base, sign in ((L.r_lo, 1.0), (L.r_hi, -1.0)):
                r = r_base + i * L.nb + np.arange(L.nb)
                add(r, L.ix + i * n + bs, 1.0)
                add(r, e, sign * self.slack_scale)
        add(L.r_eps + np.arange(L.nb), e, 1.0)

        rows, cols = np.concatenate(rows), np.concatenate(cols)
        vals = np.concatenate(vals)
        # Convert with markers so that we learn where every COO entry lands in CSC order
        # (and that no two entries collide, which would be summed).
        marker = np.arange(1, count + 1, dtype=float)
        A = sp.coo_matrix((marker, (rows, cols)), shape=(L.n_con, L.n_var)).tocsc()
        A.sort_indices()
        if A.nnz != count:
            raise AssertionError("horizon QP: duplicate entries in the constraint pattern")
        order = A.data.astype(np.int64) - 1  # CSC position -> COO id
        pos = np.empty(count, np.int64)
        pos[order] = np.arange(count)  # COO id -> CSC position
        A.data = vals[order].copy()
        return sp.csc_matrix(A), pos[ad_ids], pos[bd_ids]

    def _shift_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """Gather indices that move a solution (z, y) one stage forward (warm start)."""
        L = self.layout
        n, k = L.n, L.k

        def shifted(base: int, stages: int, width: int) -> np.ndarray:
            src = np.minimum(np.arange(stages) + 1, stages - 1)
            return (base + src[:, None] * width + np.arange(width)).ravel()

        z = np.concatenate([shifted(L.ix, L.Np, n), shifted(L.iu, L.Nc, k),
                            L.ie + np.arange(L.nb)])
        y = np.concatenate([shifted(L.r_dyn, L.Np, n), shifted(L.r_u, L.Nc, k),
                            shifted(L.r_du, L.Nc, L.nr), shifted(L.r_lo, L.Np, L.nb),
                            shifted(L.r_hi, L.Np, L.nb), L.r_eps + np.arange(L.nb)])
        return z.astype(np.int64), y.astype(np.int64)

    # -- updates (cheap, in place) -----------------------------------------------------
    def set_dynamics(self, Ad: np.ndarray, Bd: np.ndarray, dd: np.ndarray) -> None:
        """Write the prediction model into A's data and the dynamics rows' bounds.

        Parameters
        ----------
        Ad : (n, n) or (Np, n, n) array
        Bd : (n, k) or (Np, n, k) array
        dd : (n,) or (Np, n) array
            One affine model for all stages, or one per stage i = 0 … Np−1
            (x(i+1) = Ad_i x(i) + Bd_i u(i) + dd_i).
        """
        L = self.layout
        data = self.A.data
        if Ad.ndim == 2:
            data[self._pos_Ad] = -Ad[self.Ad_mask]
            data[self._pos_Bd] = -Bd[self.Bd_mask]
            self.Ad0 = Ad
            self.dd[:] = dd
        else:
            data[self._pos_Ad] = -Ad[1:, self.Ad_mask]
            data[self._pos_Bd] = -Bd[:, self.Bd_mask]
            self.Ad0 = Ad[0]
            self.dd[:] = dd
        rows = slice(L.r_dyn, L.r_dyn + L.Np * L.n)
        self.l[rows] = self.dd.ravel()
        self.l[L.r_dyn:L.r_dyn + L.n] += self.Ad0 @ self.x0
        self.u[rows] = self.l[rows]

    def set_initial_state(self, x0: np.ndarray) -> None:
        """x(0) (n,), SI: moves Ad_0 x(0) + dd_0 into the first dynamics rows."""
        L = self.layout
        self.x0 = np.asarray(x0, float)
        b = self.Ad0 @ self.x0 + self.dd[0]
        self.l[L.r_dyn:L.r_dyn + L.n] = b
        self.u[L.r_dyn:L.r_dyn + L.n] = b

    def set_previous_input(self, u_prev: np.ndarray) -> None:
        """u(−1) (k,), the input applied last: enters the first Δu cost and Δu rows."""
        L = self.layout
        self.u_prev = np.asarray(u_prev, float)
        self.q[L.iu:L.iu + L.k] = self._q_u0_base - 2.0 * self.Rdu * self.u_prev
        if L.nr:
            ri = list(L.rate_inputs)
            r = slice(L.r_du, L.r_du + L.nr)
            self.l[r] = self.u_prev[ri] + self._du_lo
            self.u[r] = self.u_prev[ri] + self._du_hi

    def set_reference(self, x_ref: np.ndarray) -> None:
        """State set point r (n,), SI."""
        L = self.layout
        self.x_ref = np.asarray(x_ref, float)
        g = -2.0 * self.Qy * self.x_ref
        self.q[L.ix:L.iu] = np.tile(g, L.Np)
        if self.P_N is not None:
            last = slice(L.ix + (L.Np - 1) * L.n, L.iu)
            self.q[last] -= 2.0 * self.P_N @ self.x_ref

    def set_input_target(self, u_target: np.ndarray) -> None:
        """u_t (k,), SI: the input the input weight pulls towards."""
        L = self.layout
        self.u_target = np.asarray(u_target, float)
        mult = L.input_multiplicity()
        g = -2.0 * mult[:, None] * self.Ru * self.u_target
        self.q[L.iu:L.ie] = g.ravel()
        self._q_u0_base = g[0].copy()
        self.set_previous_input(self.u_prev)

    def set_input_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """u_min, u_max (k,), SI, hard."""
        L = self.layout
        r = slice(L.r_u, L.r_du)
        self.l[r] = np.tile(lo, L.Nc)
        self.u[r] = np.tile(hi, L.Nc)

    def set_rate_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """du_min, du_max (r,) per sample for the rate-limited inputs, SI, hard."""
        L = self.layout
        self._du_lo, self._du_hi = np.asarray(lo, float), np.asarray(hi, float)
        r = slice(L.r_du, L.r_lo)
        self.l[r] = np.tile(self._du_lo, L.Nc)
        self.u[r] = np.tile(self._du_hi, L.Nc)
        self.set_previous_input(self.u_prev)

    def set_state_bounds(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Bounds (b,) of the bounded states, SI, for stages 1 … Np."""
        L = self.layout
        self.state_lo, self.state_hi = np.asarray(lo, float), np.asarray(hi, float)
        self.l[L.r_lo:L.r_hi] = np.tile(self.state_lo, L.Np)
        self.u[L.r_lo:L.r_hi] = np.inf
        self.l[L.r_hi:L.r_eps] = -np.inf
        self.u[L.r_hi:L.r_eps] = np.tile(self.state_hi, L.Np)

    def set_slack_caps(self, caps: np.ndarray) -> None:
        """Upper bounds (b,) of the slacks: ∞ makes a state's bounds soft, 0 hard."""
        L = self.layout
        self.l[L.r_eps:] = 0.0
        self.u[L.r_eps:] = caps

    # -- solutions ---------------------------------------------------------------------
    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X (Np, n), U (Nc, k), ε (b,)) from a decision vector (n_var,)."""
        L = self.layout
        return (z[L.ix:L.iu].reshape(L.Np, L.n), z[L.iu:L.ie].reshape(L.Nc, L.k),
                z[L.ie:])

    def shift(self, z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Primal (n_var,) and dual (n_con,) solutions moved one stage ahead."""
        return z[self._shift_z], y[self._shift_y]

    def matrices(self) -> tuple[sp.csc_matrix, np.ndarray, sp.csc_matrix, np.ndarray, np.ndarray]:
        """Copies of (P, q, A, l, u) as they stand."""
        return self.P.copy(), self.q.copy(), self.A.copy(), self.l.copy(), self.u.copy()


def reachability(A_pattern: np.ndarray) -> np.ndarray:
    """Boolean (n, n): entries of e^{A t} that can be nonzero given A's nonzero pattern."""
    n = A_pattern.shape[0]
    R = np.eye(n, dtype=bool) | A_pattern.astype(bool)
    while True:
        R2 = (R.astype(np.int64) @ R.astype(np.int64)) > 0
        if (R2 == R).all():
            return R
        R = R2
