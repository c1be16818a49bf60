import numpy as np
import pytest

from stocoll.backend import make_backend
from stocoll.grid import PeriodicBox, SpectralGrid


@pytest.fixture(params=["fftw", "scipy"])
def setup(request):
    grid = SpectralGrid(PeriodicBox(0.5, 12))
    return grid, make_backend(grid, library=request.param, threads=1)


def test_box_rejects_bad_values():
    with pytest.raises(ValueError, match="box length"):
        PeriodicBox(-1.0, 16)
    with pytest.raises(ValueError, match="grid points"):
        PeriodicBox(1.0, 15)


def test_dealias_cutoff_is_two_thirds_rule():
    for n, cut in ((12, 3), (16, 5), (64, 21), (128, 42)):
        grid = SpectralGrid(PeriodicBox(1.0, n))
        assert grid.dealias_cutoff == cut
        assert 3 * cut < n  # products of retained modes never alias onto retained modes


def test_parseval_and_transform_convention(setup):
    grid, b = setup
    rng = np.random.default_rng(0)
    u = b.empty_physical(3)
    u[...] = rng.standard_normal(u.shape)
    c = b.empty_spectral(3)
    b.forward(u, c)
    c /= grid.n**3
    # <u.u> = sum_full |c|^2 = sum_half weight |c|^2
    assert np.isclose(np.mean(np.sum(u**2, axis=0)), np.sum(grid.weight * np.abs(c) ** 2), rtol=1e-12)
    back = b.empty_physical(3)
    scratch = c.copy()
    b.inverse(scratch, back)  # unnormalised inverse of the coefficients gives u back
    assert np.allclose(back, u, atol=1e-12)


def test_derivative_of_sine(setup):
    grid, b = setup
    x = grid.physical_coordinates()
    k0 = grid.box.kappa0
    X = x[:, None, None] + 0 * x[None, :, None] + 0 * x[None, None, :]
    f = b.empty_physical()
    f[...] = np.sin(2 * k0 * X)
    c = b.empty_spectral()
    b.forward(f, c)
    kx = grid.wavevector[0][:, None, None]
    d = 1j * kx * c / grid.n**3
    out = b.empty_physical()
    b.inverse(d, out)
    assert np.allclose(out, 2 * k0 * np.cos(2 * k0 * X), atol=1e-9 * k0)


def test_shell_spectrum_sums_to_energy():
    grid = SpectralGrid(PeriodicBox(1.0, 16))
    rng = np.random.default_rng(1)
    c = (rng.standard_normal((3,) + grid.spectral_shape) + 1j * rng.standard_normal((3,) + grid.spectral_shape))
    c *= grid.dealias_mask
    density = 0.5 * grid.weight * np.sum(np.abs(c) ** 2, axis=0)
    assert np.isclose(grid.shell_spectrum(density).sum(), density.sum(), rtol=1e-12)


def test_enforce_hermitian_makes_real_field(setup):
    grid, b = setup
    rng = np.random.default_rng(2)
    c = (rng.standard_normal(grid.spectral_shape) + 1j * rng.standard_normal(grid.spectral_shape)) * grid.dealias_mask
    grid.enforce_hermitian(c)
    u = b.empty_physical()
    b.inverse(c.copy(), u)
    c2 = b.empty_spectral()
    b.forward(u, c2)
    # a Hermitian half-layout field survives the round trip to a real field unchanged
    assert np.allclose(c2, c * grid.n**3, atol=1e-10 * grid.n**3)
