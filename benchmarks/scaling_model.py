"""Weak-scaling model of stocoll on many MPI ranks, from per-rank costs measured here and message volumes.

    python benchmarks/scaling_model.py                       # the inputs recorded below
    python benchmarks/scaling_model.py --measure             # measure the per-rank costs on this machine first
    python benchmarks/scaling_model.py --bandwidth 12.5e9 --latency 5e-6 --ranks-per-node 1 64

Every rank holds ``N^3 / P`` grid points and ``10^6`` case-I particles (one cloud, the paper's flow, 10
sub-steps per fluid step). Per fluid step and rank the model adds:

compute (measured on one rank, one thread, and scaled)
    ``T_fluid = 39 t_fft(N^3/P) + c_point N^3/P`` with ``t_fft = c_fft (N^3/P) log2(N^3)`` (39 transforms
    per LES step, RK3 with Smagorinsky); ``T_particles = 10 c_model 10^6`` (push, DPS, CSOP-LFA).
communication (modelled; the volumes are those the code sends, checked against the bytes counted by
``CommClock`` in the two-rank benchmarks)
    transforms: slab, one all-to-all over the P ranks per transform, each rank sending the ``(P-1)/P``
    of its ``16 N^2 (N/2+1) / P`` bytes; pencil ``P1 x P2``, two all-to-alls per transform within groups
    of ``P2`` (consecutive ranks) and ``P1`` (stride ``P2``). An all-to-all over a group of ``G`` costs
    ``(G-1) alpha`` plus, per partner, its bytes at the on-node rate if the partner shares the node, else
    at ``beta / r`` (the node's link shared by its ``r`` ranks, which all exchange at once). Four small
    reductions per step (energy, dissipation, CFL, NaN check).
    particles: the velocity's ghost layer (tricubic: 2 planes below, 3 above, along each split axis; one
    ``Sendrecv`` each way); migration (one reduction, one pickled all-to-all of the particles that left,
    ``2 (P-1)`` messages: mpi4py sends the sizes first); DPS per sub-step two pickled all-to-alls (the halo
    and the owners' outcomes; ``152`` bytes per ghost) and two reductions, with a halo of ``h`` cells on
    each face of each split axis; CSOP-LFA per sub-step two small reductions and, per step, the block
    counts' two ghost cells on each face, summed into their owners and filled back (int32). Messages to
    the neighbours along an axis stay on the node when the neighbours' rank stride is below ``r``.

``E = T_compute / (T_compute + T_communication)``: the efficiency of weak scaling against a rank that
computes the same share without communicating. The "nb" columns replace what the code does with
all-to-alls of particles (migration, DPS halos) by exchanges with the neighbouring ranks only (one
``Sendrecv`` each way per split axis, corners forwarded as the ghost layers are): the route the model
says to take.

Not in the model: waiting for the slowest rank (load imbalance, preferential concentration, operating
system noise), contention in the network beyond the shared node link, the statistics' gathers on rank 0
(at the statistics interval), and the startup (initial placement is whole on every rank).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from stocoll.particles import BYTES_PER_PARTICLE

#: per-rank costs, one thread (1 rank x 1 thread runs of benchmarks/mpi_fluid.py and mpi_particles.py,
#: 2026-12-16, the medians of the two runs in docs/scaling.md)
RECORDED = {
    "fft_128": 7.8e-3,        # s per 128^3 real-to-complex transform (serial, pyFFTW, one thread)
    "step_128": 0.617,        # s per 128^3 LES step (39 transforms + everything else)
    "push": 0.685 / 6.25e6,   # s per particle sub-step: tricubic, Schiller-Naumann, Verlet, 625 000 on 64^3
    "dps": 1.85 / 6.25e6,     # the same with DPS (alpha 0.044)
    "csop-lfa": 0.94 / 6.25e6,  # the same with CSOP-LFA (local n_p)
    "onnode": 3.6e9,          # B/s per rank of an all-to-all between two ranks of this machine (slab benchmark)
}
#: communication seconds per step measured on 2 ranks of this machine (comm share x step, the two runs of
#: docs/scaling.md): the LES at 64^3 and 128^3, and 625 000 case-I particles on 64^3 (push, DPS, CSOP-LFA)
MEASURED_TWO_RANKS = {"les 64": (0.011, 0.012), "les 128": (0.089, 0.080)}
#: case I's DPS halo (d_p, twice the largest displacement, one cell), in grid cells, and its ghosts' bytes
HALO_CELLS = 2.9
GHOST_BYTES = 104 + 48
#: bytes a migrating particle carries (x, v, u_f, ids, coefficients)
PARTICLE_BYTES = BYTES_PER_PARTICLE
#: mean |v_x| dt / dx of the paper's flow on its grid (0.24 m/s x 6.75e-4 s / 2 mm): cells moved per step
CELLS_PER_STEP = 0.08
PARTICLES_PER_RANK = 1.0e6
SUBSTEPS = 10
TRANSFORMS = 39
MODELS = ("push", "dps", "csop-lfa")


@dataclass(frozen=True)
class Network:
    """``alpha`` [s] per message, ``beta`` [B/s] of a node's link, ``r`` ranks per node, on-node rate [B/s]."""

    alpha: float
    beta: float
    r: int
    onnode: float


def alltoall(group: int, stride: int, sent: float, net: Network, messages: int = 1) -> float:
    """Seconds of an all-to-all in a group of ``group`` ranks ``stride`` apart, ``sent`` bytes per rank."""
    if group <= 1:
        return 0.0
    partners = group - 1
    same_node = max(0, min(group, max(1, net.r // stride)) - 1)
    each = sent / partners
    return messages * partners * net.alpha + same_node * each / net.onnode + \
        (partners - same_node) * each / (net.beta / net.r)


def rate(ranks: int, net: Network) -> float:
    """Bytes per second of one rank's messages in a run on ``ranks``: on-node if they all fit on one node,
    else the node's link shared by its ranks (neighbours and reductions are taken to leave the node)."""
    return net.onnode if ranks <= net.r else net.beta / net.r


def allreduce(ranks: int, nbytes: float, net: Network) -> float:
    """Seconds of a sum of ``nbytes`` over ``ranks`` (recursive doubling for the latency, reduce-scatter and
    all-gather for the volume)."""
    if ranks <= 1:
        return 0.0
    return 2 * math.log2(ranks) * net.alpha + 2 * nbytes * (ranks - 1) / ranks / rate(ranks, net)


def neighbour_exchange(ranks: int, stride: int, messages: int, sent: float, net: Network) -> float:
    """Seconds of ``messages`` messages of ``sent`` bytes in all to the neighbours along one split axis,
    ranks ``stride`` apart: on the node when ``stride`` is below its ``r`` ranks (or every rank is on it)."""
    on_node = stride < net.r or ranks <= net.r
    return messages * net.alpha + sent / (net.onnode if on_node else net.beta / net.r)


def transform_bytes(n: int, p: int, group: int | None = None) -> float:
    """Bytes one rank sends in one all-to-all of a transform: the ``(G-1)/G`` of its ``16 N^2 (N/2+1) / P``
    bytes of spectral coefficients that go to the other ``G - 1`` ranks of its group (slab: ``G = P``)."""
    g = p if group is None else group
    return 16 * n * n * (n // 2 + 1) / p * (g - 1) / g


def process_grid(layout: str, p: int, n: int) -> tuple[int, int] | None:
    """``(P1, P2)`` (slab: ``(P, 1)``) or ``None`` when the layout does not fit (as the code's own rule)."""
    if layout == "slab":
        return (p, 1) if p <= n else None
    p1 = 2 ** (int(math.log2(p)) // 2)
    p2 = p // p1
    p1, p2 = max(p1, p2), min(p1, p2)
    return (p1, p2) if p1 <= n and p2 <= n // 2 + 1 and p1 * p2 == p else None


def project(n: int, p: int, layout: str, net: Network, cost: dict,
            per_rank: float = PARTICLES_PER_RANK) -> dict | None:
    """Per-step seconds (compute, communication by part) of one rank with ``per_rank`` particles, and the
    efficiencies."""
    grid = process_grid(layout, p, n)
    if grid is None:
        return None
    p1, p2 = grid
    points = n**3 / p
    c_fft = cost["fft_128"] / (128**3 * math.log2(128**3))
    c_point = (cost["step_128"] - TRANSFORMS * cost["fft_128"]) / 128**3
    fluid = TRANSFORMS * c_fft * points * math.log2(n**3) + c_point * points
    if layout == "slab":
        per_fft = alltoall(p, 1, transform_bytes(n, p), net)
    else:
        per_fft = alltoall(p2, 1, transform_bytes(n, p, p2), net) + alltoall(p1, p2, transform_bytes(n, p, p1), net)
    t_fft_comm = TRANSFORMS * per_fft + 4 * allreduce(p, 8, net)
    # the split axes: block width in cells, rank stride of the neighbours, face in grid points
    b0, b1 = n / p1, (n / p2 if p2 > 1 else n)
    ghost_planes = 5  # tricubic: 2 below, 3 above (stencil and one cell of displacement)
    axes = [(b0, p2, b1 * n)] + ([(b1, 1, (b0 + ghost_planes) * n)] if p2 > 1 else [])
    # velocity ghost layer: one Sendrecv each way per axis
    t_ghost = sum(neighbour_exchange(p, st, 2, ghost_planes * face * 24, net) for _, st, face in axes)
    # migration: one reduction and a pickled all-to-all (sizes first) of the particles that left
    moving = [per_rank * 2 * CELLS_PER_STEP / w for w, _, _ in axes]
    migrate = allreduce(p, 16, net) + alltoall(p, 1, sum(moving) * PARTICLE_BYTES, net, messages=2)
    migrate_nb = allreduce(p, 16, net) + sum(neighbour_exchange(p, st, 2, m * PARTICLE_BYTES, net)
                                             for m, (_, st, _) in zip(moving, axes))
    # DPS, per sub-step: the halo and the outcomes (two pickled all-to-alls), the reach and the check
    ghosts = [per_rank * 2 * HALO_CELLS / w for w, _, _ in axes]
    dps = SUBSTEPS * (2 * alltoall(p, 1, sum(ghosts) * GHOST_BYTES / 2, net, messages=2) + 2 * allreduce(p, 8, net))
    dps_nb = SUBSTEPS * (sum(2 * neighbour_exchange(p, st, 2, g * GHOST_BYTES / 2, net)
                             for g, (_, st, _) in zip(ghosts, axes)) + 2 * allreduce(p, 8, net))
    # CSOP-LFA: two small reductions per sub-step; per step the block counts' two ghost cells, summed into
    # the owners and filled back (four Sendrecv per axis, int32)
    lfa = SUBSTEPS * 2 * allreduce(p, 32, net) + sum(neighbour_exchange(p, st, 4, 4 * 2 * 2 * 2 * face, net)
                                                     for _, st, face in axes)
    particles = {m: SUBSTEPS * per_rank * cost[m] for m in MODELS}
    comm = {"push": t_ghost + migrate, "dps": t_ghost + migrate + dps, "csop-lfa": t_ghost + migrate + lfa}
    comm_nb = {"push": t_ghost + migrate_nb, "dps": t_ghost + migrate_nb + dps_nb,
               "csop-lfa": t_ghost + migrate_nb + lfa}
    out = {"n": n, "p": p, "layout": layout, "grid": grid, "fluid": fluid, "fluid_comm": t_fft_comm,
           "E_fluid": fluid / (fluid + t_fft_comm),
           # the transforms' exchanges hidden behind the other fields' transforms (not implemented)
           "E_fluid_overlap": fluid / max(fluid, t_fft_comm),
           "memory": points * 256 + per_rank * PARTICLE_BYTES * 2.5}
    for m in MODELS:
        compute = fluid + particles[m]
        out[f"E_{m}"] = compute / (compute + t_fft_comm + comm[m])
        out[f"E_{m}_nb"] = compute / (compute + t_fft_comm + comm_nb[m])
        out[f"comm_{m}"] = t_fft_comm + comm[m]
        out[f"compute_{m}"] = compute
    return out


def measure() -> dict:
    """The per-rank costs on this machine now: 128^3 LES step and transform, particle sub-steps (625 000)."""
    sys.path.insert(0, str(Path(__file__).parent))
    import mpi_fluid
    import mpi_particles
    from stocoll.parallel import world

    comm = world()
    fluid = mpi_fluid.measure(128, 4, 1, comm)
    seconds = mpi_particles.step_seconds(625_000, 2, comm)[0]
    cost = dict(RECORDED)
    cost.update(fft_128=fluid["fft"], step_128=fluid["step"],
                **{m: seconds[m] / (625_000 * SUBSTEPS) for m in MODELS})
    return cost


def this_machine(cost: dict) -> list[str]:
    """The model's communication on 2 ranks of one node of this machine against the measured."""
    net = Network(2e-6, 25e9, 2, cost["onnode"])
    lines = ["Check on this machine (2 ranks, one node; model: on-node rate, 2 us per message):", ""]
    for n in (64, 128):
        m = project(n, 2, "slab", net, cost)
        measured = MEASURED_TWO_RANKS[f"les {n}"]
        lines.append(f"  LES {n}^3: model {1e3 * m['fluid_comm']:.1f} ms of communication per step, measured "
                     f"{', '.join(f'{1e3 * t:.0f}' for t in measured)} ms (waiting for the other rank included)")
    return lines


def _row(cells: list) -> str:
    return "| " + " | ".join(cells) + " |"


def report(net: Network, cost: dict) -> list[str]:
    """The model's tables as Markdown lines."""
    lines = [f"network: alpha {net.alpha * 1e6:g} us, node link {net.beta / 1e9:g} GB/s, {net.r} rank(s) per node "
             f"(on-node {net.onnode / 1e9:g} GB/s per rank); per rank {PARTICLES_PER_RANK:.0e} case-I particles", ""]
    lines.append("Weak scaling along N^3/P = 128^3 (seconds per fluid step and rank; E = compute / (compute + "
                 "communication); 'overlapped': each exchange hidden behind the next field's transforms, not implemented; "
                 "'nb': migration and DPS halos exchanged with the neighbours only)")
    lines.append("")
    lines.append(_row(["P", "N", "layout", "fluid s", "fluid comm s", "E fluid", "E fluid overlapped", "E push",
                       "E push nb", "E DPS", "E DPS nb", "E CSOP-LFA", "E CSOP-LFA nb"]))
    lines.append(_row(["---"] * 13))
    for p, n in ((8, 256), (64, 512), (512, 1024), (4096, 2048)):
        for layout in ("slab", "pencil"):
            m = project(n, p, layout, net, cost)
            if m is None:
                lines.append(_row([str(p), str(n), layout] + ["does not fit"] + [""] * 9))
                continue
            lines.append(_row([str(p), str(n), f"{layout} {m['grid'][0]}x{m['grid'][1]}" if layout == "pencil"
                               else layout, f"{m['fluid']:.3f}", f"{m['fluid_comm']:.3f}", f"{m['E_fluid']:.2f}",
                               f"{m['E_fluid_overlap']:.2f}",
                               f"{m['E_push']:.2f}", f"{m['E_push_nb']:.2f}", f"{m['E_dps']:.2f}",
                               f"{m['E_dps_nb']:.2f}", f"{m['E_csop-lfa']:.2f}", f"{m['E_csop-lfa_nb']:.2f}"]))
    lines.append("")
    lines.append("Every grid on every rank count: E of the LES with collision-free particles (slab / pencil), "
                 "memory per rank (GiB; '*' above 4 GiB, a core's share of a typical node)")
    lines.append("")
    sizes = (256, 512, 1024, 2048)
    lines.append(_row(["P"] + [f"{n}^3" for n in sizes]))
    lines.append(_row(["---"] * (1 + len(sizes))))
    for p in (8, 64, 512, 4096):
        cells = [str(p)]
        for n in sizes:
            s = project(n, p, "slab", net, cost)
            q = project(n, p, "pencil", net, cost)
            mem = (s or q)["memory"] / 2**30 if (s or q) else 0
            cells.append(f"{s['E_push']:.2f} / " if s else "- / ")
            cells[-1] += (f"{q['E_push']:.2f}" if q else "-") + f" ({mem:.1f}{'*' if mem > 4 else ''})"
        lines.append(_row(cells))
    return lines


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bandwidth", type=float, default=25e9, help="a node's link [B/s] (default 25e9)")
    ap.add_argument("--latency", type=float, default=2e-6, help="per message [s] (default 2e-6)")
    ap.add_argument("--ranks-per-node", type=int, nargs="+", default=[1, 32])
    ap.add_argument("--measure", action="store_true", help="measure the per-rank costs on this machine first")
    args = ap.parse_args(argv)
    cost = measure() if args.measure else dict(RECORDED)
    print("per-rank costs: " + ", ".join(f"{k} {v:.4g}" for k, v in cost.items()))
    print()
    print("\n".join(this_machine(cost)))
    for r in args.ranks_per_node:
        net = Network(args.latency, args.bandwidth, r, cost["onnode"])
        print()
        print("\n".join(report(net, cost)))


if __name__ == "__main__":
    main()
