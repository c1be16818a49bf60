"""The scaling model's committed output (docs/scaling.md includes it) is what the script prints now."""

import contextlib
import io
import sys
from pathlib import Path

ROOT = Path(__file__).parents[2]


def test_the_committed_projection_is_the_scripts_output():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import scaling_model

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        scaling_model.main([])
    assert out.getvalue() == (ROOT / "docs" / "validation" / "scaling_model.txt").read_text(), \
        "rerun: python benchmarks/scaling_model.py > docs/validation/scaling_model.txt"


def test_alltoall_cost_splits_partners_on_and_off_the_node():
    """Eight ranks, four per node, 7 MB sent: 3 partners on the node at the on-node rate, 4 off it at the
    link's quarter, 7 latencies."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from scaling_model import Network, alltoall

    net = Network(alpha=1e-6, beta=4e9, r=4, onnode=2e9)
    expected = 7 * 1e-6 + 3 * 1e6 / 2e9 + 4 * 1e6 / 1e9
    assert abs(alltoall(8, 1, 7e6, net) - expected) < 1e-15
