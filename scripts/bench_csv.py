"""Large CSV files through ``spm fk``: wall time and peak memory of the whole command.

Writes a legs file of N rows (t, l1..l6 along the paper trajectory, repeated), then runs
``spm fk FILE -o OUT`` in a child process and prints its wall time and peak resident memory
(the target: 2 million rows within 20 s and 1 GB), and the reader alone in this process.

    python scripts/bench_csv.py [--rows 2000000] [--columns legs|all]
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from pc_host.cli._common import leg_names  # noqa: E402
from pc_host.cli._kinematics_cmd import LEG_SCHEMA  # noqa: E402
from pc_host.csv_table import read_csv_file, write_csv_file  # noqa: E402
from pc_host.trajectory import load_trajectory, sample_uniform  # noqa: E402
from shared.config import load_config  # noqa: E402
from shared.kinematics import Kinematics  # noqa: E402


def legs_file(path: Path, rows: int, all_columns: bool) -> float:
    """Write ``rows`` rows of the paper trajectory's legs at 1 kHz (cycled); seconds taken."""
    t0 = time.perf_counter()
    sample = sample_uniform(load_trajectory("paper-smooth"), 1000.0)
    l, ld, ldd = Kinematics(load_config().geometry).leg_motion(
        sample.pose, sample.pose_rate, sample.pose_acc)
    idx = np.arange(rows) % len(sample)
    t = np.arange(rows) * 1e-3
    header, columns = ["t", *leg_names("l")], [t, *l[idx].T]
    if all_columns:
        header += [*leg_names("ld"), *leg_names("ldd")]
        columns += [*ld[idx].T, *ldd[idx].T]
    write_csv_file(path, header, columns)
    return time.perf_counter() - t0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, default=2_000_000)
    p.add_argument("--columns", choices=("legs", "all"), default="legs",
                   help="t,l1..l6 (default) or the 19 columns spm ik writes")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "legs.csv", Path(tmp) / "poses.csv"
        made = legs_file(src, args.rows, args.columns == "all")
        print(f"input: {args.rows} rows, {args.columns} columns, "
              f"{src.stat().st_size / 1e6:.0f} MB, written in {made:.1f} s")
        t0 = time.perf_counter()
        table = read_csv_file(src, LEG_SCHEMA)
        read_s = time.perf_counter() - t0
        print(f"read_csv_file alone: {read_s:.2f} s ({len(table.lines) / read_s / 1e6:.2f} M "
              "rows/s)")
        del table
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pc_host.cli", "fk", str(src), "-o",
                               str(out)], cwd=REPO, capture_output=True, text=True,
                              timeout=600)
        wall = time.perf_counter() - t0
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(f"spm fk: exit {done.returncode}, {wall:.1f} s wall, peak RSS {peak_mb:.0f} MB "
              f"(target: 2e6 rows within 20 s and 1 GB)")
        print("  " + done.stderr.strip().replace("\n", "\n  "))
    return 0


if __name__ == "__main__":
    sys.exit(main())
