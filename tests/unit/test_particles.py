"""Particle kernels: drag relaxation, interpolation order, tracers on an analytic flow, wrap-around, placement."""

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial import cKDTree

from stocoll.particles import kernels as K
from stocoll.particles import make_cloud, particle_count, random_positions

L = 0.128


def uniform_field(n, value):
    u = np.empty((3, n, n, n))
    for i in range(3):
        u[i] = value[i]
    return u


def run(u, x, v, inv_tau, re_coef, dt, substeps, scheme=0, law=0, integrator=0):
    n = u.shape[1]
    uf = np.empty_like(x)
    K.interpolate(K.point_major(u), K.whole_frame(n), x, n / L, scheme, uf)
    K.advance(x, v, uf, K.point_major(u), K.whole_frame(n), n / L, L, inv_tau, re_coef, dt, substeps, scheme, law, integrator,
              K.NO_GRAVITY, K.NO_IMPULSE)
    return uf


@pytest.mark.parametrize("integrator", [K.VERLET, K.EXPONENTIAL])
def test_stokes_relaxation_in_uniform_flow(integrator):
    """v(t) = U (1 - exp(-t/tau)), x(t) = x0 + U (t - tau (1 - exp(-t/tau)))."""
    U = np.array([0.3, -0.2, 0.1])
    tau, dt, steps = 0.02, 2e-4, 250
    u = uniform_field(8, U)
    x = np.full((3, 1), 0.05)
    v = np.zeros((3, 1))
    run(u, x, v, np.array([1 / tau]), np.zeros(1), dt, steps, integrator=integrator)
    t = dt * steps
    v_exact = U * (1 - np.exp(-t / tau))
    x_exact = (0.05 + U * (t - tau * (1 - np.exp(-t / tau)))) % L
    tol = 1e-12 if integrator == K.EXPONENTIAL else 1e-5  # exact vs second order, (dt/tau)^2 = 1e-4
    np.testing.assert_allclose(v[:, 0], v_exact, atol=tol * 0.3)
    np.testing.assert_allclose(x[:, 0], x_exact, atol=tol * 0.3 * t)


def test_verlet_is_second_order():
    U = np.array([0.3, 0.0, 0.0])
    u = uniform_field(8, U)
    errs = []
    for dt in (4e-3, 2e-3, 1e-3):
        x, v = np.full((3, 1), 0.01), np.zeros((3, 1))
        run(u, x, v, np.array([1 / 0.01]), np.zeros(1), dt, int(round(0.02 / dt)))
        errs.append(abs(v[0, 0] - 0.3 * (1 - np.exp(-2.0))))
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, 2.0, atol=0.1)


def test_schiller_naumann_relaxation():
    """dv/dt = (U - v) f_D(Re) / tau_St with Re = rho_f d |U - v| / mu, against an accurate ODE solution."""
    U = np.array([0.5, 0.0, 0.0])
    tau_st, re_coef = 0.035, 1.17 * 6.56e-4 / 1.72e-5  # case I particles: Re_p = 22 at |w| = 0.5 m/s
    u = uniform_field(8, U)
    x, v = np.full((3, 1), 0.02), np.zeros((3, 1))
    t_end, dt = 0.05, 5e-5
    run(u, x, v, np.array([1 / tau_st]), np.array([re_coef]), dt, int(round(t_end / dt)), law=K.SCHILLER_NAUMANN,
        integrator=K.EXPONENTIAL)

    def rhs(t, y):
        w = 0.5 - y[0]
        return [w * (1 + 0.15 * (re_coef * abs(w)) ** 0.687) / tau_st]

    ref = solve_ivp(rhs, (0, t_end), [0.0], rtol=1e-12, atol=1e-14).y[0, -1]
    stokes = 0.5 * (1 - np.exp(-t_end / tau_st))
    assert ref > stokes * 1.1  # the correction matters here
    # exponential integrator with tau frozen per sub-step: first order in dt * d(tau)/dt
    assert v[0, 0] == pytest.approx(ref, rel=2e-4)


def smooth_field(n):
    x = np.arange(n) * L / n
    k = 2 * np.pi / L
    X, Y, Z = np.meshgrid(x, x, x, indexing="ij")
    f = lambda X, Y, Z: np.stack([np.sin(k * X) * np.cos(2 * k * Y) + np.cos(k * Z),  # noqa: E731
                                  np.cos(k * X + 0.3) * np.sin(k * Z),
                                  np.sin(k * (X + Y + Z))])
    return f(X, Y, Z), f


@pytest.mark.parametrize("scheme,order", [(K.TRILINEAR, 2), (K.TRICUBIC, 4)])
def test_interpolation_order(scheme, order):
    rng = np.random.default_rng(0)
    pts = rng.random((3, 2000)) * L
    errs = []
    for n in (16, 32, 64):
        u, f = smooth_field(n)
        out = np.empty_like(pts)
        K.interpolate(K.point_major(u), K.whole_frame(n), pts, n / L, scheme, out)
        errs.append(np.abs(out - f(*pts)).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(rates > order - 0.25), rates


def test_interpolation_is_exact_at_nodes_and_periodic():
    n = 16
    u, f = smooth_field(n)
    pts = np.array([[0.0, L / n * 3, L - 1e-17], [0.0, L / n * 5, 0.0], [L / n, 0.0, L - 1e-17]])
    for scheme in (K.TRILINEAR, K.TRICUBIC):
        out = np.empty_like(pts)
        K.interpolate(K.point_major(u), K.whole_frame(n), pts, n / L, scheme, out)
        np.testing.assert_allclose(out, f(*pts), atol=1e-9)


@pytest.mark.parametrize("scheme,order", [(K.TRILINEAR, 2), (K.TRICUBIC, 4)])
def test_tracers_follow_abc_pathlines_at_the_interpolation_order(scheme, order):
    """tau_p -> 0 particles in a steady ABC flow follow its pathlines; the path error falls as dx^order.

    With tau_p -> 0 the exponential integrator becomes x' = x + u_f(x) dt (forward Euler on the
    interpolated field); the reference is the same map on the exact field, so the difference is
    the interpolation error alone, accumulated along the path.
    """
    k = 2 * np.pi / L
    A, B, C = 0.3, 0.2, 0.25

    def vel(x, y, z):
        return np.array([A * np.sin(k * z) + C * np.cos(k * y), B * np.sin(k * x) + A * np.cos(k * z),
                         C * np.sin(k * y) + B * np.cos(k * x)])

    rng = np.random.default_rng(3)
    x0 = rng.random((3, 50)) * L
    dt, steps = 2e-4, 1000
    ref = x0.copy()
    for _ in range(steps):
        ref = (ref + vel(*ref) * dt) % L
    errs = []
    for n in (24, 48):
        g = np.arange(n) * L / n
        u = vel(*np.meshgrid(g, g, g, indexing="ij"))
        x = x0.copy()
        uf = np.empty_like(x)
        K.interpolate(K.point_major(u), K.whole_frame(n), x, n / L, scheme, uf)
        v = uf.copy()
        K.advance(x, v, uf, K.point_major(u), K.whole_frame(n), n / L, L, np.full(50, 1e9), np.zeros(50), dt, steps, scheme, 0,
                  K.EXPONENTIAL, K.NO_GRAVITY, K.NO_IMPULSE)
        errs.append(np.abs((x - ref + L / 2) % L - L / 2).max())
    assert errs[1] < 0.05 * L * (2.0 ** -order) ** 2  # small in absolute terms, too
    assert np.log2(errs[0] / errs[1]) > order - 0.3, errs


def test_wrap_around_keeps_positions_in_box():
    u = uniform_field(8, [1.0, -1.0, 0.5])
    x = np.array([[L - 1e-4], [1e-4], [L * 0.5]])
    v = np.array([[1.0], [-1.0], [0.5]])
    run(u, x, v, np.array([1.0]), np.zeros(1), 1e-3, 10, integrator=K.EXPONENTIAL)
    assert np.all((x >= 0) & (x < L))
    np.testing.assert_allclose(x[:, 0], [(L - 1e-4 + 0.01) % L, (1e-4 - 0.01) % L, L * 0.5 + 0.005], atol=1e-14)


@pytest.mark.parametrize("alpha", [0.014, 0.05])
def test_initial_positions_do_not_overlap(alpha):
    d = 2.5e-3
    n = particle_count(alpha, L, d)
    pos = random_positions(n, L, d, seed=5)
    assert pos.shape == (3, n) and np.all((pos >= 0) & (pos < L))
    dist, _ = cKDTree(pos.T, boxsize=L).query(pos.T, k=2)
    assert dist[:, 1].min() >= d


def test_impossible_packing_is_a_clear_error():
    with pytest.raises(ValueError, match="volume fraction"):
        random_positions(10_000, L, 0.01, seed=0)


def test_sort_by_cell_keeps_particles_and_ids():
    c = make_cloud(5000, L, 1e-3, 25.0, seed=1)
    c.v[...] = np.arange(3 * 5000).reshape(3, -1)
    c.set_fluid(1.17, 1.72e-5)
    before = {int(i): (c.x[:, j].copy(), c.v[:, j].copy()) for j, i in enumerate(c.ids)}
    c.sort_by_cell(16, L)
    cells = [(int(c.x[0, p] * 16 / L) * 16 + int(c.x[1, p] * 16 / L)) * 16 + int(c.x[2, p] * 16 / L)
             for p in range(c.count)]
    assert np.all(np.diff(cells) >= 0)
    for j, i in enumerate(c.ids):
        np.testing.assert_array_equal(before[int(i)][0], c.x[:, j])
        np.testing.assert_array_equal(before[int(i)][1], c.v[:, j])


def test_a_models_particle_array_moves_with_its_particles():
    """A collision model's per-particle array follows its particles through re-sorting, removal and appending,
    and a checkpoint; a name the cloud has, or one of another length, is refused."""
    c = make_cloud(3000, L, 1e-3, 25.0, seed=2)
    c.set_fluid(1.17, 1.72e-5)
    c.add_particle_array("memory", np.stack([c.ids * 1.0, -c.ids * 1.0, c.ids * 2.0]))
    c.sort_by_cell(16, L)
    np.testing.assert_array_equal(c.memory[0], c.ids)
    gone = c.take(c.ids % 3 == 0)
    np.testing.assert_array_equal(gone["memory"][1], -gone["ids"])
    c.extend([gone])
    np.testing.assert_array_equal(c.memory[2], 2.0 * c.ids)
    state = c.state()
    d = make_cloud(3000, L, 1e-3, 25.0, seed=3)
    d.load_state(state)
    assert d.particle_arrays == c.particle_arrays
    np.testing.assert_array_equal(d.memory, c.memory)
    with pytest.raises(ValueError, match="'uf': the cloud has an attribute"):
        c.add_particle_array("uf", np.zeros((3, c.count)))
    with pytest.raises(ValueError, match="last axis must be the 3000 particles"):
        c.add_particle_array("other", np.zeros((3, 10)))


def test_same_result_with_one_and_two_threads():
    rng = np.random.default_rng(2)
    u = rng.standard_normal((3, 16, 16, 16))
    x0 = rng.random((3, 3000)) * L
    results = []
    try:
        for threads in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(threads)
            x, v = x0.copy(), np.zeros_like(x0)
            run(u, x, v, np.full(3000, 30.0), np.full(3000, 45.0), 1e-4, 10, scheme=K.TRICUBIC,
                law=K.SCHILLER_NAUMANN)
            results.append((x, v))
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][1], results[1][1])


@pytest.mark.parametrize("scheme,order", [(K.TRILINEAR, 2), (K.TRICUBIC, 4)])
def test_interpolation_of_a_spectral_field_against_exact_evaluation(scheme, order):
    """A band-limited random field on grids of 16, 32, 64: the error against the exact Fourier sum falls as dx^order."""
    from stocoll.fluid.initial import random_isotropic
    from stocoll.grid import PeriodicBox, SpectralGrid
    from stocoll.particles.spectral import spectral_velocity

    rng = np.random.default_rng(4)
    pts = rng.random((3, 300)) * L
    coarse = SpectralGrid(PeriodicBox(L, 16))
    c16 = random_isotropic(coarse, 0.1, 100.0, seed=2)  # energy at |n| <= 5
    exact = spectral_velocity(coarse, c16, pts)
    errs = []
    for n in (16, 32, 64):
        g = SpectralGrid(PeriodicBox(L, n))
        c = np.zeros((3,) + g.spectral_shape, dtype=complex)
        # the same modes on a finer grid: pad the coefficients
        ix, iy, iz = (a.ravel() for a in coarse.integer_wavenumbers)
        c[:, ix[:, None, None] % n, iy[None, :, None] % n, iz[None, None, :]] = c16
        u = np.fft.irfftn(c * n**3, s=(n, n, n), axes=(1, 2, 3))
        out = np.empty_like(pts)
        K.interpolate(K.point_major(u), K.whole_frame(n), pts, n / L, scheme, out)
        errs.append(np.abs(out - exact).max())
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert rates[-1] > order - 0.3, rates


@pytest.mark.parametrize("integrator,order", [(K.VERLET, 2), (K.EXPONENTIAL, 1)])
def test_integrator_order_in_a_nonuniform_flow(integrator, order):
    """Inertial particles (tau = 0.02 s) in a steady ABC flow: error against dt -> 0 falls as dt^order.

    The exponential integrator is exact for a frozen u_f; freezing u_f over a sub-step makes it first
    order along a path through a varying field.
    """
    n, k = 32, 2 * np.pi / L
    g = np.arange(n) * L / n
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    u = np.stack([0.3 * np.sin(k * Z) + 0.25 * np.cos(k * Y), 0.2 * np.sin(k * X) + 0.3 * np.cos(k * Z),
                  0.25 * np.sin(k * Y) + 0.2 * np.cos(k * X)])
    x0 = np.random.default_rng(5).random((3, 10)) * L
    finals = []
    for dt in (4e-4, 2e-4, 1e-4, 1.25e-5):
        x, v = x0.copy(), np.zeros((3, 10))
        run(u, x, v, np.full(10, 50.0), np.zeros(10), dt, int(round(0.04 / dt)), scheme=K.TRICUBIC,
            integrator=integrator)
        finals.append(v.copy())
    errs = [np.abs(f - finals[-1]).max() for f in finals[:-1]]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(rates, order, atol=0.25)


@pytest.mark.parametrize("scheme", [K.TRILINEAR, K.TRICUBIC])
@pytest.mark.parametrize("n", [14, 16, 20, 22])
def test_spread_is_the_transpose_of_the_interpolation(scheme, n):
    """<spread(q), u> = sum_p q_p . u(x_p) for any field u (the adjoint), sum(spread(q)) = sum(q), and the
    result is the same bit for bit on 1 and 2 threads."""
    rng = np.random.default_rng(n + scheme)
    L = 0.5
    x = rng.random((3, 4000)) * L
    q = rng.standard_normal((3, 4000))
    u = rng.standard_normal((3, n, n, n))
    frame = K.whole_frame(n)
    out = np.zeros((3, n, n, n))
    K.spread(x, q, 1.0, frame, n / L, scheme, out)
    uf = np.empty_like(x)
    K.interpolate(K.point_major(u), frame, x, n / L, scheme, uf)
    assert np.sum(out * u) == pytest.approx(np.sum(q * uf), rel=1e-12)
    np.testing.assert_allclose(out.sum(axis=(1, 2, 3)), q.sum(axis=1), rtol=0, atol=1e-12)
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = np.zeros_like(out)
        K.spread(x, q, 1.0, frame, n / L, scheme, one)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(one, out)


def test_spread_slabs_of_one_parity_never_share_a_plane():
    """The slabs ``spread`` runs concurrently (same parity) touch disjoint planes of axis 0, across the
    periodic boundary too, for every grid size: the stencil of a particle in plane i reaches i-1 .. i+2."""
    for m in range(1, 70):
        nslab = max(1, (m // K.SPREAD_SLAB) // 2 * 2)
        touched = [set() for _ in range(nslab)]
        for i in range(m):
            s = i * nslab // m
            touched[s] |= {(i + a) % m for a in (-1, 0, 1, 2)}
        for s in range(nslab):
            for t in range(s + 2, nslab, 2):
                assert not touched[s] & touched[t], (m, s, t)


@pytest.mark.parametrize("scheme", [K.TRILINEAR, K.TRICUBIC])
def test_interpolation_is_the_weighted_sum_of_the_stencil_in_its_order(scheme):
    """The kernel reads the point-major copy of the field (``point_major``: (N, N, N, 4), each point's three
    components together and a zero pad) and returns, bit for bit, the stencil's weighted sum taken point by point in the order
    a, b, c with weights ``(wx_a wy_b) wz_c``, evaluated here in plain Python on the fluid's (3, N, N, N) field,
    at points whose stencils cross the periodic boundary too."""
    n = 12
    rng = np.random.default_rng(7)
    u = rng.standard_normal((3, n, n, n))
    up = K.point_major(u)
    assert up.shape == (n, n, n, 4) and up.flags.c_contiguous
    np.testing.assert_array_equal(up[..., :3], np.moveaxis(u, 0, -1))
    assert not up[..., 3].any()
    x = rng.random((3, 201)) * L  # an odd count: the tricubic pairs and the one left over
    x[:, :4] = [[0.0, L - 1e-12, 0.5 * L / n, L * (n - 0.5) / n]] * 3  # at and across the boundary
    out = np.empty_like(x)
    K.interpolate(up, K.whole_frame(n), x, n / L, scheme, out)
    for p in range(x.shape[1]):
        cells, weights = [], []
        for d in range(3):
            s = x[d, p] * (n / L)  # as the kernel: the position times the inverse spacing
            i = int(s)
            t = s - i
            if scheme == K.TRICUBIC:
                tm1, tm2, tp1 = t - 1.0, t - 2.0, t + 1.0
                w = (-t * tm1 * tm2 / 6.0, tp1 * tm1 * tm2 / 2.0, -tp1 * t * tm2 / 2.0, tp1 * t * tm1 / 6.0)
                cells.append([(i + a - 1) % n for a in range(4)])
            else:
                w = (1.0 - t, t)
                cells.append([i % n, (i + 1) % n])
            weights.append(w)
        want = [0.0, 0.0, 0.0]
        for ia, wa in zip(cells[0], weights[0]):
            for jb, wb in zip(cells[1], weights[1]):
                wab = wa * wb
                for kc, wc in zip(cells[2], weights[2]):
                    w = wab * wc
                    for comp in range(3):
                        want[comp] += w * u[comp, ia, jb, kc]
        assert list(out[:, p]) == want, p


@pytest.mark.parametrize("scheme", [K.TRILINEAR, K.TRICUBIC])
@pytest.mark.parametrize("integrator", [K.VERLET, K.EXPONENTIAL])
def test_chunk_passes_are_the_one_particle_sub_step(scheme, integrator):
    """``advance`` pushes a chunk in three passes (drag and positions, interpolation two particles at a time,
    velocities); every particle's result is, bit for bit, :func:`push_one` applied to it alone, sub-step
    after sub-step, with Schiller–Naumann drag, a body force and the drag impulse, for a count that leaves
    a short last chunk and an odd particle in it."""
    n, count, substeps, dt = 12, K.CHUNK + 7, 3, 2e-4
    rng = np.random.default_rng(11)
    up = K.point_major(0.3 * rng.standard_normal((3, n, n, n)))
    frame = K.whole_frame(n)
    x = rng.random((3, count)) * L
    v = 0.2 * rng.standard_normal((3, count))
    uf = np.empty_like(x)
    K.interpolate(up, frame, x, n / L, scheme, uf)
    inv_tau, re_coef = rng.uniform(50.0, 500.0, count), rng.uniform(0.0, 40.0, count)
    gravity = np.array([0.0, 0.0, -9.81])
    impulse = np.zeros((3, count))
    expected = [x.copy(), v.copy(), uf.copy(), np.zeros((3, count))]
    for p in range(count):
        state = tuple(a[c, p] for a in expected[:3] for c in range(3))
        for _ in range(substeps):
            new = K.push_one(*state, up, frame, n / L, L, inv_tau[p], re_coef[p], dt, scheme, K.SCHILLER_NAUMANN,
                             integrator, *gravity)
            expected[3][:, p] += np.array(new[3:6]) - state[3:6] - gravity * dt
            state = new
        for a, block in zip(expected[:3], (state[0:3], state[3:6], state[6:9])):
            a[:, p] = block
    K.advance(x, v, uf, up, frame, n / L, L, inv_tau, re_coef, dt, substeps, scheme, K.SCHILLER_NAUMANN, integrator,
              gravity, impulse)
    for got, want in zip((x, v, uf), expected[:3]):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(impulse, expected[3])


@pytest.mark.parametrize("scheme", [K.TRILINEAR, K.TRICUBIC])
def test_a_float32_field_is_read_as_the_float64_field_of_its_values(scheme):
    """``numerics.field_storage = 'float32'``: ``point_major`` rounds each component to nearest once, and the
    interpolation and the push read the float32 points widened exactly, so their results are, bit for bit,
    those of the float64 field holding the rounded values; they differ from the unrounded field's by the
    rounding alone (below 2^-24 of the field's largest value times the stencil's sum of |weights|)."""
    n, count, substeps, dt = 12, K.CHUNK + 3, 3, 2e-4
    rng = np.random.default_rng(5)
    u = 0.3 * rng.standard_normal((3, n, n, n))
    single = K.point_major(u, dtype=np.float32)
    assert single.dtype == np.float32 and single.shape == (n, n, n, 4) and single.flags.c_contiguous
    np.testing.assert_array_equal(single[..., :3], np.moveaxis(u, 0, -1).astype(np.float32))
    rounded = K.point_major(single[..., :3].astype(np.float64).transpose(3, 0, 1, 2))
    frame = K.whole_frame(n)
    x = rng.random((3, count)) * L
    v = 0.2 * rng.standard_normal((3, count))
    inv_tau, re_coef = rng.uniform(50.0, 500.0, count), rng.uniform(0.0, 40.0, count)
    states = []
    for field in (single, rounded, K.point_major(u)):
        xs, vs, uf = x.copy(), v.copy(), np.empty_like(x)
        K.interpolate(field, frame, xs, n / L, scheme, uf)
        first = uf.copy()
        K.advance(xs, vs, uf, field, frame, n / L, L, inv_tau, re_coef, dt, substeps, scheme, K.SCHILLER_NAUMANN,
                  K.VERLET, K.NO_GRAVITY, K.NO_IMPULSE)
        states.append((first, xs, vs, uf))
    for got, want in zip(states[0], states[1]):
        np.testing.assert_array_equal(got, want)
    weights = 1.0 if scheme == K.TRILINEAR else (1.25 ** 3)  # max sum |w| of the 1-D cubic stencil: 1.25
    bound = 2.0 ** -24 * np.abs(u).max() * weights
    err = np.abs(states[0][0] - states[2][0]).max()
    assert 0.0 < err <= bound


def test_point_major_refuses_other_precisions():
    with pytest.raises(ValueError, match="dtype = float16; allowed: float64, float32"):
        K.point_major(np.zeros((3, 4, 4, 4)), dtype=np.float16)
