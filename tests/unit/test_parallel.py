"""Decompositions, ownership and ghost-layer checks that need no MPI runtime."""

import os
import subprocess
import sys

import numpy as np
import pytest

from stocoll.backend.distributed import DecompositionError, process_grid
from stocoll.parallel import SerialComm
from stocoll.particles import make_cloud
from stocoll.particles.domain import BlockDomain, GhostLayerError, cells


class FakeComm(SerialComm):
    """Rank ``rank`` of ``size``; reductions are this rank's values (enough for the checks below)."""

    def __init__(self, rank, size):
        super().__init__()
        self.rank, self.size = rank, size


def slabs(n, p):
    edges = np.linspace(0, n, p + 1).round().astype(int)
    return [((int(a), int(b)), (0, n), (0, n)) for a, b in zip(edges[:-1], edges[1:])]


def test_process_grids_and_their_limits():
    assert process_grid("slab", 3, 64) == (3,)
    assert process_grid("pencil", 4, 64) == (2, 2)
    assert process_grid("auto", 8, 64) == (8,)
    assert process_grid("auto", 32, 64) == (8, 4)
    with pytest.raises(DecompositionError, match="only 16 planes"):
        process_grid("slab", 17, 16)
    with pytest.raises(DecompositionError, match="must be one of"):
        process_grid("slabs", 2, 16)


def test_owner_is_the_rank_of_the_cell_the_kernels_compute():
    n, length = 16, 1.0
    blocks = slabs(n, 3)  # 5, 6, 5 planes
    dom = BlockDomain(FakeComm(0, 3), blocks, n, length, interpolations=(1,))
    x = np.zeros((3, 5))
    x[0] = [0.0, 5 / 16 - 1e-12, 5 / 16, 1 - 1e-17, 11 / 16]
    assert list(dom.owners(x)) == [0, 0, 1, 0, 2]  # 1 - 1e-17 rounds to cell 16 = 0, as in the kernels
    assert list(cells(x[0], n / length, n)) == [0, 4, 5, 0, 11]
    assert dom.frame.tolist() == [16, -2, 0, 0] and dom.extent == [5 + 2 + 3, 16, 16]


def test_blocks_thinner_than_the_ghost_layer_are_refused():
    with pytest.raises(ValueError, match="fewer than the ghost layer of 3"):
        BlockDomain(FakeComm(0, 8), slabs(16, 8), 16, 1.0, interpolations=(1,))


def test_a_particle_beyond_the_ghost_layer_stops_the_run():
    n, length = 16, 1.0
    dom = BlockDomain(FakeComm(1, 2), slabs(n, 2), n, length, interpolations=(0,))
    cloud = make_cloud(4, length, 0.01, 1000.0, seed=1)
    cloud.x[0] = [0.5, 0.9, 0.5 - 1 / 16 + 1e-9, 0.6]  # all inside or one cell below: allowed
    dom.check_reach(cloud)
    cloud.x[0, 2] = 0.5 - 2 / 16 + 1e-9  # two cells below the block
    with pytest.raises(GhostLayerError, match="moved 2 grid cells beyond"):
        dom.check_reach(cloud)


def test_mpiexec_without_the_extra_is_one_clear_error():
    code = ("import sys; sys.modules['mpi4py'] = None\n"
            "from stocoll.parallel import world\nworld()")
    proc = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PMI_SIZE": "2"},
                          capture_output=True, text=True, check=False)
    assert proc.returncode != 0
    assert "started by mpiexec with 2 ranks, but mpi4py is not installed" in proc.stderr
    assert 'pip install -e ".[mpi]"' in proc.stderr


class _TwoRanks:
    """A stand-in domain of two ranks (one process): what ParticlePhase asks of a domain before any step."""

    ranks = 2
    rank = 0
    comm = SerialComm()

    def keep_owned(self, cloud):
        pass


def _phase_with(model):
    from stocoll.kernels import kernel_backend
    from stocoll.particles import Mover, ParticlePhase, make_cloud

    c = make_cloud(200, 0.128, 1e-3, 50.0, seed=1, name="c", mover=Mover("stokes", "trilinear", "verlet"),
                   collisions=model)
    c.set_fluid(1.2, 1.8e-5)
    return ParticlePhase([c], length=0.128, grid_points=16, dt=1e-3, substeps=2, sort_every=0,
                         kernels=kernel_backend(), domain=_TwoRanks())


def test_phase_on_ranks_refuses_a_model_that_does_not_declare_it_and_takes_the_shipped_ones():
    from stocoll.collisions import CSOP, SOP, CollisionModel, DeterministicCollisions

    class Mine(CollisionModel):
        name = "mine"

    with pytest.raises(ValueError, match="'mine' does not run across MPI ranks"):
        _phase_with(Mine())
    for model in (DeterministicCollisions(), SOP(frequency="gfa"), CSOP(frequency="lfa")):
        assert _phase_with(model).clouds[0].collisions.runs_on_ranks


def test_slab_ranges_are_mpi4py_ffts_split():
    from stocoll.backend.slab import slab_ranges

    assert slab_ranges(64, 3) == [(0, 22), (22, 43), (43, 64)]
    assert slab_ranges(16, 4) == [(0, 4), (4, 8), (8, 12), (12, 16)]
    assert [b - a for a, b in slab_ranges(10, 4)] == [3, 3, 2, 2]


def test_replace_keeps_the_order_and_appends_the_incoming_particles():
    """``ParticleCloud.replace`` (migration's one copy): the kept particles in their order, then each part's."""
    cloud = make_cloud(6, 1.0, 0.01, 1000.0, seed=2)
    before = {k: getattr(cloud, k).copy() for k in cloud.PARTICLE_ARRAYS}
    keep = np.array([True, False, True, True, False, True])
    other = make_cloud(3, 1.0, 0.01, 1000.0, seed=5)
    part = {k: getattr(other, k) for k in other.PARTICLE_ARRAYS}
    cloud.replace(keep, [part, part])
    for k in cloud.PARTICLE_ARRAYS:
        expected = np.concatenate([before[k][..., keep], part[k], part[k]], axis=-1)
        np.testing.assert_array_equal(getattr(cloud, k), expected, err_msg=k)
        assert getattr(cloud, k).flags.c_contiguous
    assert cloud.count == 10
