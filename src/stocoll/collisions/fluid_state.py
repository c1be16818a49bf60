"""CSOP conditioned on the fluid's state: the fluid velocity seen and its acceleration.

CSOP (paper Eq. 30) draws the partner of a real particle exchangeable with it
given the fluid velocity ``u_f`` it sees now. Where the fluid seen is smooth at
short lags (a turbulent fluid below the Kolmogorov time, an LES field more
so), ``u_f`` alone is not the state of the fluid seen: its future depends on
its rate of change too, and a particle's velocity, built by the drag from the
fluid's past, is correlated with that rate. A partner conditioned on ``u_f``
alone then has the particle's covariance with ``u_f`` but not with the fluid's
future, and each collision adds covariance that the drag would not have built
(``docs/stochastic.md``, why CSOP-LFA keeps too much energy).

These models condition the partner on both, per component (homogeneous flow,
zero mean velocity):

    v2 = B_u u_f + B_a a + sigma_r xi,    (B_u, B_a) = S^-1 c,    sigma_r^2 = sigma_p^2 - B . c,

with ``S`` the covariance of ``(u_f, a)`` and ``c`` their covariances with ``v``, all on-line over the cloud
(per component: the dot products over 3; running averages of time constant ``stochastic.estimates_window``),
``xi`` three standard normals. ``B_u u_f + B_a a`` is the best linear prediction of ``v`` from the fluid's
state and ``sigma_r^2`` what it leaves, so ``v2`` has the particle's variance and its covariances with ``u_f``
and ``a``: the two are exchangeable given the fluid's state, and the collisions keep, on average, the energy
and both covariances (the argument of CSOP's Eq. 18, with the state in place of ``u_f``). ``R_pp`` does not
enter; the one implied, ``B . c / sigma_p^2``, is written as ``model_r_pp``. When ``a`` carries no
information (the first step, or a flow that does not change), ``B_a = 0`` and the partner is Eq. 54's.

The two models differ in the acceleration ``a`` (frozen over a fluid step's sub-steps, like the fluid
velocity):

- ``csop-acceleration`` (:class:`AccelerationCSOP`): ``a_f = (u_f(t_n) - u_f(t_{n-1})) / dt_f``, the fluid
  acceleration seen along the particle's own path over the last fluid step. It holds ``v . grad u``, a part
  set by the particle's own velocity, which a neighbour at the same place does not share.
- ``csop-fluid-acceleration`` (:class:`FluidAccelerationCSOP`): the fluid's own (Lagrangian) acceleration
  ``Du/Dt = du/dt + u . grad u`` at the particle, a field that every particle at that place shares, by a
  semi-Lagrangian difference (:func:`fluid_acceleration`).

**Neighbours correlated beyond the fluid's state** (``stochastic.residual_correlation = rho``): real
particles that meet came from nearby and share more of their history than the fluid at their place, so their
residuals ``v - B s`` (``s = (u_f, a)``, ``B = (B_u, B_a)``) are correlated. With ``rho`` the partner is

    v2 = B s + rho (v1 - B s) + sqrt(1 - rho^2) sigma_r xi,

exchangeable with the real particle given ``s`` (the same conditional mean and variance, residual correlation
``rho``), so the argument above holds and the collisions keep the energy and both covariances on average. Its
relative velocity is the residuals' difference, of variance ``2 (1 - rho) sigma_r^2`` per component. ``rho``
is a number, or ``'cells'``: the cloud's own, on-line, from the pairs of its particles listed next to each other
(by id) in one grid cell (``cell_pair_sums``), as running sums of time constant ``estimates_window``
(``residual_correlation`` bounds it to ``RHO_LIMIT``).

The frequency is the LFA's (Eq. 36, the local or global ``n_p``); the acceptance, impact point and
update are CSOP's (:mod:`.stochastic`). Each model keeps one per-particle array on its cloud (sorted,
migrated between ranks and checkpointed with the particles). One size class, global estimates, and the
collisions of whole fluid steps only (``stocoll.collide`` is refused).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..particles.domain import MARGIN, GhostLayerError
from .cells import rank_cells
from .estimates import ModelStatistics
from .frequency import collision_probability, gfa_frequency
from .model import COLLISION_MODELS
from .stochastic import STOCHASTIC_VARIABLES, StochasticCollisions

#: the running moments, per particle, in this order: <v.v>, <v.u_f>, <u_f.u_f>, <v.a_f>, <u_f.a_f>, <a_f.a_f>
STATE_MOMENTS = ("vv", "vu", "uu", "va", "ua", "aa")
#: the per-particle array the cloud carries for ``csop-acceleration``: u_f at the start of the last fluid step [m/s]
LAST_STEP = "uf_last_step"
#: the per-particle array the cloud carries for ``csop-fluid-acceleration``: the fluid velocity of the last
#: fluid step at the departure point of the fluid now at the particle [m/s]
DEPARTURE = "uf_departure"


def state_moments(v: np.ndarray, uf: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """Sums over the particles of ``v.v, v.u_f, u_f.u_f, v.a_f, u_f.a_f, a_f.a_f`` (6,), from ``v``, ``uf``
    [m/s] and ``rate`` [m/s^2], each (3, n)."""
    def dot(a, b):
        return float(np.einsum("ij,ij->", a, b))

    return np.array([dot(v, v), dot(v, uf), dot(uf, uf), dot(v, rate), dot(uf, rate), dot(rate, rate)])


def state_coefficients(moments) -> tuple[float, float, float]:
    """``(B_u, B_a, sigma_r)`` of the partner ``B_u u_f + B_a a_f + sigma_r xi`` from the moments per particle
    of :data:`STATE_MOMENTS` (dot products, so each over 3 is a per-component covariance).

    ``(B_u, B_a)`` solve ``S B = c`` with ``S = [[<u.u>, <u.a>], [<u.a>, <a.a>]]``, ``c = (<v.u>, <v.a>)``;
    where ``S`` is singular to round-off (``a_f`` zero, or a multiple of ``u_f``), ``B_a = 0`` and ``B_u =
    <v.u>/<u.u>`` (Eq. 54). ``sigma_r^2 = (<v.v> - B . c) / 3``, at least 0.
    """
    vv, vu, uu, va, ua, aa = (float(m) for m in moments)
    det = uu * aa - ua * ua
    if uu > 0 and aa > 0 and det > 1e-12 * uu * aa:
        bu = (aa * vu - ua * va) / det
        ba = (uu * va - ua * vu) / det
    else:
        bu = vu / uu if uu > 0 else 0.0
        ba = 0.0
    explained = bu * vu + ba * va
    return bu, ba, math.sqrt(max(vv - explained, 0.0) / 3.0)


#: the largest residual correlation an on-line estimate gives the partner (``|rho|``): the partner keeps
#: a share of its own noise, ``sqrt(1 - rho^2) >= 0.31``
RHO_LIMIT = 0.95
#: the output variables of the models: the stochastic models' and the residual correlation used
STATE_VARIABLES = {**STOCHASTIC_VARIABLES, "model_residual_correlation": (
    "1", "correlation of the partner's residual v - B s with the real particle's (stochastic.residual_correlation)")}


def correlated_partner(sigma_r: float, rho: float) -> tuple[float, float, float]:
    """``(a, b, c)`` of the partner ``v2 = a v1 + b (B s) + c xi`` whose residual ``v2 - B s`` has the real
    particle's variance ``sigma_r^2`` [m^2/s^2] and correlation ``rho`` (in (-1, 1)) with the particle's
    residual ``v1 - B s``:

        v2 = B s + rho (v1 - B s) + sqrt(1 - rho^2) sigma_r xi,   (a, b, c) = (rho, 1 - rho, sqrt(1 - rho^2) sigma_r);

    ``rho = 0`` gives ``(0, 1, sigma_r)``, the partner independent of the particle given the state ``s``."""
    if not (math.isfinite(rho) and -1.0 < rho < 1.0):
        raise ValueError(f"residual correlation rho = {rho!r}: must be a number in (-1, 1)")
    return rho, 1.0 - rho, math.sqrt(1.0 - rho * rho) * sigma_r


def colliding_correlation(rho: float) -> float:
    """The residual correlation of the pairs that collide, ``(7 rho - 1) / (7 - rho)``, where partners whose
    residual is correlated ``rho`` with the particle's (isotropic Gaussian, per-component variance ``sigma_r^2``,
    at one fluid state) are selected in proportion to ``|w| = |r1 - r2|`` (the LFA's, and a dilute gas's,
    selection).

    ``s = r1 + r2`` and ``d = r1 - r2`` are independent, of per-component variances ``2 (1 + rho)`` and
    ``2 (1 - rho)`` (in ``sigma_r^2``); weighting by ``|d|`` (a chi of 3 degrees) raises the second by
    ``<|d|^3> / (3 <|d|> <d_x^2>) = 4/3`` and leaves the first, and ``cov / var = (s^2 - d^2) / (s^2 + d^2)``
    per component. ``rho = 0`` gives the hard-sphere gas's -1/7."""
    s2, d2 = 2.0 * (1.0 + rho), 2.0 * (1.0 - rho) * 4.0 / 3.0
    return (s2 - d2) / (s2 + d2)


def prior_correlation(colliding: float) -> float:
    """The residual correlation of the partners before selection, from that of the pairs that collided
    (:func:`colliding_correlation` inverted): ``(1 + 7 c) / (7 + c)``."""
    return (1.0 + 7.0 * colliding) / (7.0 + colliding)


def colliding_mean_speed(sigma_r: float, rho: float) -> float:
    """Mean ``|w|`` [m/s] of the pairs that collide (as :func:`colliding_correlation` selects them):
    ``<|d|^2> / <|d|> = 1.5 sqrt(pi) sqrt(1 - rho) sigma_r``."""
    return 1.5 * math.sqrt(math.pi) * math.sqrt(1.0 - rho) * sigma_r


def cell_pair_sums(r: np.ndarray, starts: np.ndarray, order: np.ndarray) -> np.ndarray:
    """``(sum r_i . r_j, sum (r_i . r_i + r_j . r_j) / 2, pairs)`` (3,) over the pairs of particles listed next
    to each other in one cell: entries ``k, k + 1`` of ``order`` within one cell's range of ``starts``
    (:func:`~stocoll.collisions.cells.cell_lists`: cells in C order, by id within a cell), so the pairs and
    the order of the sums depend on the cells and ids alone. ``r`` (3, m) [m/s]. The ratio of the first two is
    the correlation of ``r`` between neighbours of a cell."""
    listed = int(starts[-1])
    if listed < 2:
        return np.zeros(3)
    cell = np.repeat(np.arange(starts.size - 1), np.diff(starts))
    same = cell[:-1] == cell[1:]
    i = order[:listed - 1][same]
    j = order[1:listed][same]
    ri, rj = r[:, i], r[:, j]
    return np.array([float(np.einsum("ij,ij->", ri, rj)),
                     0.5 * (float(np.einsum("ij,ij->", ri, ri)) + float(np.einsum("ij,ij->", rj, rj))),
                     float(i.size)])


def residual_correlation(sums) -> float:
    """The residual correlation the partner uses from the running ``cell_pair_sums`` per pair ``(<r_i .
    r_j>, <(r_i . r_i + r_j . r_j) / 2>)``: their ratio, bounded to ``[-RHO_LIMIT, RHO_LIMIT]``; 0 while
    there is none (no pairs yet)."""
    cross, own = float(sums[0]), float(sums[1])
    if not (math.isfinite(cross) and math.isfinite(own) and own > 0):
        return 0.0
    return min(max(cross / own, -RHO_LIMIT), RHO_LIMIT)


def fluid_acceleration(u_now: np.ndarray, u_departure: np.ndarray, dt: float) -> np.ndarray:
    """The fluid's Lagrangian acceleration ``Du/Dt = du/dt + (u . grad) u`` [m/s^2] at the particles, (3, n):

        Du/Dt (x, t_n) = (u(x, t_n) - u(x - u(x, t_{n-1}) dt, t_{n-1})) / dt + O(dt),

    from ``u_now = u(x, t_n)`` and ``u_departure = u(x - u dt, t_{n-1})`` (3, n) [m/s] (the second taken at the
    end of the last fluid step, the kernel backend's ``interpolate_departure``) and the fluid step ``dt`` [s]."""
    return (u_now - u_departure) / dt


@COLLISION_MODELS.register("csop-acceleration")
class AccelerationCSOP(StochasticCollisions):
    """CSOP with the partner conditioned on the fluid velocity seen and its rate of change along the particle's
    path (the module docstring derives it); the LFA's frequency."""

    partner = "csop"  # the base class's inputs (R_fp, R_pp) are written for comparison; the partner is below
    correlated_residuals = True
    output_variables = STATE_VARIABLES
    #: the per-particle array the model keeps on its cloud
    carried = LAST_STEP
    #: what the acceleration is, for messages and descriptions
    acceleration = "a_f along the path"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        s = self.settings
        self.state_estimates = ModelStatistics(s.estimates_window, count=len(STATE_MOMENTS))
        self.rate = np.zeros((3, 0))
        self.state_coefs = np.zeros(2)
        rho = s.residual_correlation
        self.residual_estimates = ModelStatistics(s.estimates_window, count=2) if rho == "cells" else None
        self.given_rho = None if rho == "cells" else float(rho)
        self.last_inputs["model_residual_correlation"] = math.nan
        self._lists = (np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64))  # starts, order

    @classmethod
    def check_config(cls, cloud_config) -> None:
        """Refuse, from the settings alone, what the model does not do: the GFA, estimates per cell, given
        ``R_fp`` or variances (its partner needs the moments of the acceleration too), size classes."""
        cls._check_foreign_settings(cloud_config)
        s = cloud_config.stochastic
        name, model = cloud_config.name, cloud_config.collisions
        if s.frequency != "lfa":
            raise ValueError(f"cloud {name!r}: stochastic.frequency = {s.frequency!r} with collisions = "
                             f"{model!r}: the model draws its partner for the local frequency; allowed: 'lfa'")
        if s.estimates != "global":
            raise ValueError(f"cloud {name!r}: stochastic.estimates = {s.estimates!r} with collisions = "
                             f"{model!r}: its moments are the cloud's; allowed: 'global'")
        for key in ("q_p2", "q_fatp2", "r_fp"):
            if getattr(s, key) != "online":
                raise ValueError(f"cloud {name!r}: stochastic.{key} = {getattr(s, key)!r} with collisions = "
                                 f"{model!r}: its partner is built from the cloud's own moments of v, u_f and "
                                 f"the acceleration; allowed: 'online'")

    def describe(self) -> str:
        rho = self.settings.residual_correlation
        beyond = "" if rho == 0.0 else (", residual correlation of the cell's neighbours" if rho == "cells"
                                        else f", residual correlation {rho:g}")
        return (f"CSOP conditioned on u_f and {self.acceleration}-{self.frequency.describe()}{beyond}, "
                f"g0 {self.settings.g0}, e_c = {self.restitution:g}")

    def bind(self, cloud, length: float, grid_points: int, dt: float, substeps: int, comm=None) -> None:
        super().bind(cloud, length, grid_points, dt, substeps, comm)
        if self.classes > 1:
            raise ValueError(f"cloud {self.stream!r}: collisions = {self.name!r} with {self.classes} size "
                             f"classes: the model is of one size class")
        cloud.add_particle_array(self.carried, cloud.uf.copy())

    def initialize(self, cloud, kernels) -> None:
        """Start from the initial state: ``u_f`` of the start as the last step's (no acceleration in the first
        step)."""
        super().initialize(cloud, kernels)
        getattr(cloud, self.carried)[...] = cloud.uf
        self._blend_state(cloud, cloud.uf, np.zeros_like(cloud.uf))

    def rate_arguments(self) -> tuple[np.ndarray, np.ndarray]:
        """The LFA kernel's ``rate`` (the acceleration (3, n) [m/s^2]) and ``state_coefs`` ``(B_u, B_a)``."""
        return self.rate, self.state_coefs

    def advance(self, cloud, ctx) -> list:
        """One fluid step: the acceleration (``_state``), the moments of the fluid's state blended into the
        running averages, then the fused push and LFA collisions."""
        if self._bound is None:
            self.bind(cloud, ctx.length, ctx.grid_points, ctx.dt * ctx.substeps, ctx.substeps)
        uf, self.rate = self._state(cloud, ctx)
        self._blend_state(cloud, uf, self.rate)
        if self.residual_estimates is not None:
            self._blend_residuals(cloud, ctx, uf, self.rate)
        return super().advance(cloud, ctx)

    def _blend_residuals(self, cloud, ctx, uf: np.ndarray, rate: np.ndarray) -> None:
        """The residuals ``v - B_u u_f - B_a a`` of the cloud's particles (``B`` of the running moments), and
        their ``cell_pair_sums`` over the grid cells (a rank's own, which hold its particles at the start
        of a fluid step) blended into the running averages."""
        bu, ba, _ = state_coefficients(self.state_estimates.moments)
        r = cloud.v - bu * uf - ba * rate
        shape, frame = rank_cells(ctx.domain, self.n)
        starts, order = self._lists
        cells = int(np.prod(shape))
        if starts.size != cells + 1:
            starts = np.zeros(cells + 1, dtype=np.int64)
        if order.size < cloud.count:
            order = np.empty(int(1.2 * cloud.count) + 16, dtype=np.int64)
        self._lists = (starts, order)
        listed = ctx.kernels.pair_lists(cloud.x, cloud.ids, self.n / self.length, frame, shape, starts, order,
                                        numba.get_num_threads())
        if listed != cloud.count:
            raise RuntimeError(f"cloud {self.stream!r}: {cloud.count - listed} particles outside this rank's block "
                               "at the start of a fluid step; stochastic.residual_correlation = 'cells' needs each "
                               "rank to hold the particles of its cells")
        sums = self.comm.allreduce_sum(cell_pair_sums(r, starts, order))
        if sums[2] > 0:
            self.residual_estimates.update(sums[:2] / sums[2], self.dt)

    @property
    def rho(self) -> float:
        """The residual correlation the partner uses: the given one, or the cloud's on-line
        (``residual_correlation``)."""
        if self.given_rho is not None:
            return self.given_rho
        return residual_correlation(self.residual_estimates.moments)

    def _state(self, cloud, ctx) -> tuple[np.ndarray, np.ndarray]:
        """``(u_f, a_f)`` at the start of the step, each (3, n): ``a_f`` from the cloud's ``u_f`` now and at the
        start of the last step (which becomes the ``u_f`` of now)."""
        last = getattr(cloud, LAST_STEP)
        rate = (cloud.uf - last) / self.dt
        last[...] = cloud.uf
        return cloud.uf, rate

    def _blend_state(self, cloud, uf: np.ndarray, rate: np.ndarray) -> None:
        sums = self.comm.allreduce_sum(state_moments(cloud.v, uf, rate))  # a rank without particles: 0
        self.state_estimates.update(sums / max(self.total, 1), self.dt)

    def model_inputs(self) -> dict[str, float]:
        """The partner's coefficients from the running moments (``stocoll.collisions.fluid_state.state_coefficients``) into the kernel's
        tables (``coefs = (0, 1, sigma_r)``, ``state_coefs = (B_u, B_a)``), and the inputs written to the time
        series: the cloud's ``R_fp``, the implied ``R_pp``, ``St_t``, ``q_p^2`` and Eq. 45's frequency."""
        est = self.estimates
        bu, ba, sigma_r = state_coefficients(self.state_estimates.moments)
        vv = float(self.state_estimates.moments[0])
        self.state_coefs[:] = (bu, ba)
        sp2 = vv / 3.0
        r_fp = est.r_fp
        f_gfa = gfa_frequency(self.g0, self.diameter, self.number_density, sp2, r_fp)
        rho = self.rho
        a, b, c = correlated_partner(sigma_r, rho)
        self.coefs[:] = (a, b, c, collision_probability(f_gfa, self.dtp))
        r_pp = 1.0 - 3.0 * sigma_r * sigma_r * (1.0 - rho) / vv if vv > 0 else math.nan
        return {"a": a, "b": b, "c": c, "r_fp": r_fp, "r_pp": r_pp,
                "st_t": est.st_t(self._lagrangian_time()), "q_p2": 1.5 * sp2, "f_gfa": f_gfa, "rho_r": rho}

    def _finish_step(self, cloud, active: bool, inp: dict, time: float, records=None,
                     collisions: int | None = None) -> list:
        """The base model's end of a step, and the residual correlation used written with the inputs."""
        out = super()._finish_step(cloud, active, inp, time, records, collisions)
        self.last_inputs["model_residual_correlation"] = float(inp.get("rho_r", math.nan)) if active else math.nan
        return out

    def collide(self, cloud, step: int, substep: int, kernels) -> list:
        raise ValueError(f"cloud {self.stream!r}: collisions = {self.name!r} needs the fluid steps' fluid "
                         f"velocity for its acceleration, so it collides only in whole fluid steps of its cloud; "
                         f"the collisions of one sub-step alone (stocoll.collide) are offered by 'sop' and 'csop'")

    def state(self) -> dict:
        out = super().state()
        out["state_estimates"] = self.state_estimates.state()
        if self.residual_estimates is not None:
            out["residual_estimates"] = self.residual_estimates.state()
        return out

    def load_state(self, d: dict) -> None:
        super().load_state(d)
        self.state_estimates.load_state(d["state_estimates"])
        if self.residual_estimates is not None:
            self.residual_estimates.load_state(d["residual_estimates"])


@COLLISION_MODELS.register("csop-fluid-acceleration")
class FluidAccelerationCSOP(AccelerationCSOP):
    """CSOP with the partner conditioned on the fluid velocity seen and the fluid's own acceleration ``Du/Dt``
    at the particle (``fluid_acceleration``); the LFA's frequency.

    After each fluid step, once its particles are on their ranks (:meth:`after_step`), the model interpolates
    the step's field at the departure points ``x - u_f dt`` into the cloud's ``uf_departure``; at the start of
    the next step it interpolates the new field at the particles, and the two give ``Du/Dt``. Two
    interpolations per particle and fluid step beyond the push.
    """

    carried = DEPARTURE
    acceleration = "Du/Dt of the fluid"

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._departure_for = None  # the fluid step the departure values are for (None: the first; -1: used)

    def initialize(self, cloud, kernels) -> None:
        """Start from the initial state: the initial ``u_f`` as the departure values (``Du/Dt = 0`` in the first
        step)."""
        super().initialize(cloud, kernels)
        self._departure_for = None

    def _state(self, cloud, ctx) -> tuple[np.ndarray, np.ndarray]:
        """``(u(x, t_n), Du/Dt(x, t_n))`` at the particles, each (3, n)."""
        if self._departure_for is not None and self._departure_for != ctx.step:
            raise RuntimeError(f"cloud {self.stream!r}: collisions = {self.name!r} in fluid step {ctx.step} "
                               f"without the departure values of the step before: the driver must call the "
                               f"model's after_step at the end of every fluid step "
                               f"(stocoll.particles.phase.ParticlePhase does)")
        self._departure_for = -1
        now = np.empty_like(cloud.uf)
        ctx.kernels.interpolate(ctx.points, ctx.frame, cloud.x, ctx.inv_dx, cloud.mover.codes[0], now)
        return now, fluid_acceleration(now, getattr(cloud, DEPARTURE), self.dt)

    def after_step(self, cloud, ctx) -> None:
        """The step's fluid velocity at the departure points of the fluid now at the particles, into the cloud's
        ``uf_departure`` (the particles on their owning ranks, ``ctx`` the step's; on MPI ranks a departure point
        must stay within the ghost layer, as a particle must)."""
        if ctx.domain is not None:
            worst = ctx.domain.reach(np.mod(cloud.x - cloud.uf * self.dt, self.length))
            if worst > MARGIN:
                raise GhostLayerError(
                    f"cloud {self.stream!r}: collisions = {self.name!r}: a departure point x - u_f dt lies {worst} "
                    f"grid cells beyond its rank's block; the ghost layer of the velocity field allows {MARGIN}: "
                    f"lower numerics.time_step (the fluid moved more than a grid cell in a step)")
        ctx.kernels.interpolate_departure(ctx.points, ctx.frame, cloud.x, cloud.uf, self.dt, self.length,
                                          ctx.inv_dx, cloud.mover.codes[0], getattr(cloud, DEPARTURE))
        self._departure_for = ctx.step + 1

    def state(self) -> dict:
        """The base model's checkpoint state and the step the departure values are for."""
        out = super().state()
        out["departure_for"] = -2 if self._departure_for is None else self._departure_for
        return out

    def load_state(self, d: dict) -> None:
        """Restore the checkpoint state of :meth:`state`."""
        super().load_state(d)
        step = int(d["departure_for"])
        self._departure_for = None if step == -2 else step
