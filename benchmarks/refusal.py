"""How fast and how lean tandem refuses hostile inputs: time and peak memory. JSON out.

Each hostile input runs as ``tandem simulate FILE --out DIR`` in its own process, whose
wall time and peak resident memory (``wait4``'s ``ru_maxrss``) are measured:

* ``duration = 10000`` at ``control_dt = 0.001`` (a log of tens of GB);
* a sensor stiffness of 1e12 (no integrator finishes it in time);
* a 500-joint URDF as the arms' model (12 GB in Pinocchio without tandem's caps);
* ``/dev/zero`` as the scenario file;
* a TOML value nested 5000 deep.

Goals: every one exits 2 with one line, in ≤ 10 s and ≤ 1 GB. Run:
``python benchmarks/refusal.py``.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOALS = {"seconds": 10.0, "peak_mb": 1024.0}


def _chain(joints: int) -> str:
    inertia = 'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"'
    inertial = f'<inertial><mass value="1"/><inertia {inertia}/></inertial>'
    parts = ['<robot name="chain">', f'<link name="l0">{inertial}</link>']
    for i in range(1, joints + 1):
        parts.append(f'<link name="l{i}">{inertial}</link>')
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            '<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
            '<limit lower="-3" upper="3" effort="10" velocity="1"/></joint>'
        )
    return "\n".join([*parts, "</robot>"])


def _cases(folder: Path) -> dict[str, Path]:
    point = (ROOT / "scenarios" / "point1d.toml").read_text(encoding="utf-8")
    demo = (ROOT / "scenarios" / "demo.toml").read_text(encoding="utf-8")
    urdf = folder / "chain500.urdf"
    urdf.write_text(_chain(500), encoding="utf-8")
    texts = {
        "long_run_log": re.sub(r"(?m)^duration = .*$", "duration = 10000.0", point),
        "stiffness_1e12": re.sub(r"(?m)^stiffness = .*$", "stiffness = 1e12", point),
        "urdf_500_joints": demo.replace(
            'model = "planar2"', f'model = "{urdf}"\nee_frame = "l500"'
        ),
        "nested_5000": point + "deep = " + "[" * 5000 + "]" * 5000 + "\n",
    }
    files = {"dev_zero": Path("/dev/zero")}
    for name, text in texts.items():
        files[name] = folder / f"{name}.toml"
        files[name].write_text(text, encoding="utf-8")
    return files


def _measure(scenario: Path, out: Path) -> dict[str, object]:
    cli = "from tandem.cli import app; app()"  # what the `tandem` command runs
    command = [sys.executable, "-c", cli, "simulate", str(scenario), "--out", str(out)]
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    assert process.stdout is not None
    output = process.stdout.read().decode(errors="replace")
    _, status, usage = os.wait4(process.pid, 0)
    seconds = time.perf_counter() - start
    lines = output.strip().splitlines()
    return {
        "exit_code": os.waitstatus_to_exitcode(status),
        "seconds": round(seconds, 3),
        "peak_mb": round(usage.ru_maxrss / 1024.0, 1),  # ru_maxrss is in kB on Linux
        "lines": len(lines),
        "first_line": lines[0][:160] if lines else "",
    }


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        results = {
            name: _measure(path, folder / f"out_{name}") for name, path in _cases(folder).items()
        }
    met = all(
        r["exit_code"] == 2
        and float(r["seconds"]) <= GOALS["seconds"]  # type: ignore[arg-type]
        and float(r["peak_mb"]) <= GOALS["peak_mb"]  # type: ignore[arg-type]
        for r in results.values()
    )
    out = {
        "cases": results,
        "goals": GOALS,
        "all_refused_within_goals": met,
        "load_average": os.getloadavg(),
        "cpus": os.cpu_count(),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
