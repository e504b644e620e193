"""How fast and how lean tandem refuses hostile inputs: time and peak memory. JSON out.

Each hostile input runs as one ``tandem`` command in its own process, whose wall time
and peak resident memory (``wait4``'s ``ru_maxrss``) are measured. ``tandem simulate``:

* ``duration = 10000`` at ``control_dt = 0.001`` (a log of tens of GB);
* a sensor stiffness of 1e12 (no integrator finishes it in time);
* a 500-joint URDF as the arms' model (12 GB in Pinocchio without tandem's caps);
* ``/dev/zero`` as the scenario file;
* a TOML value nested 5000 deep;
* ``--log-dt nan`` and ``1e300``, ``MUJOCO_GL=bogus``.

``tandem sweep``: ``/dev/zero``, a 2 GiB (sparse) file, an axis of ``num = 10**9``,
``[sweep.random]`` over ±1.7e308, a TOML date, nesting 50,000 deep, ``--workers 0``,
``--scheduler`` at a local HTTP server. ``tandem distribute``: ``/dev/zero``, nesting
100,000 deep (TOML and JSON), a 5000-digit integer, a wrench of 1e308, a FIFO nobody
writes to, no file. Click's
own usage errors: ``tandem bench --duration 1``, ``tandem frobnicate``.

Goals: every one exits 2 with one line, in ≤ 10 s and ≤ 1 GB. Run:
``python benchmarks/refusal.py``.
"""

from __future__ import annotations

import http.server
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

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


def _http_server() -> str:
    """A local HTTP server (no dask scheduler) for ``--scheduler``; its tcp:// address."""
    server = http.server.HTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return f"tcp://127.0.0.1:{server.server_address[1]}"


def _cases(folder: Path) -> dict[str, tuple[list[str], dict[str, str]]]:
    """Each case: the ``tandem`` arguments and what it adds to the environment."""
    point = (ROOT / "scenarios" / "point1d.toml").read_text(encoding="utf-8")
    demo = (ROOT / "scenarios" / "demo.toml").read_text(encoding="utf-8")
    urdf = folder / "chain500.urdf"
    urdf.write_text(_chain(500), encoding="utf-8")
    deep = "[" * 100_000 + "]" * 100_000
    jacobians = ", ".join([str(np.eye(6, 2).tolist())] * 2)
    texts = {
        "long_run_log": re.sub(r"(?m)^duration = .*$", "duration = 10000.0", point),
        "stiffness_1e12": re.sub(r"(?m)^stiffness = .*$", "stiffness = 1e12", point),
        "urdf_500_joints": demo.replace(
            'model = "planar2"', f'model = "{urdf}"\nee_frame = "l500"'
        ),
        "nested_5000": point + "deep = " + "[" * 5000 + "]" * 5000 + "\n",
    }
    sweeps = {
        "sweep_num_1e9": '"leader.kp" = { start = 1.0, stop = 2.0, num = 1000000000 }',
        "sweep_random_1.7e308": None,
        "sweep_datetime": '"leader.kp" = [1979-05-27]',
        "sweep_nested_50000": '"leader.kp" = ' + "[" * 50_000 + "]" * 50_000,
        "sweep_grid": '"leader.kp" = [50.0, 100.0]',
    }
    random = '[sweep.random]\nsamples = 3\n"leader.kp" = { low = -1.7e308, high = 1.7e308 }'
    for name, axis in sweeps.items():
        table = random if axis is None else "[sweep.grid]\n" + axis
        texts[name] = point + "\n" + table + "\n"
    problems = {
        "distribute_nested_100000_toml": ("toml", f"wrench = {deep}"),
        "distribute_nested_100000_json": ("json", f'{{"wrench": {deep}}}'),
        "distribute_5000_digits": ("json", '{"wrench": [' + "9" * 5000 + "]}"),
        "distribute_wrench_1e308": (
            "json",
            '{"wrench": [1e308, 0, -1e308, 0, 0, 1e308], "biases": [[0, 0], [0, 0]], '
            f'"jacobians": [{jacobians}]}}',
        ),
    }
    files = {}
    for name, text in texts.items():
        files[name] = folder / f"{name}.toml"
        files[name].write_text(text, encoding="utf-8")
    for name, (kind, text) in problems.items():
        files[name] = folder / f"{name}.{kind}"
        files[name].write_text(text, encoding="utf-8")
    fifo = folder / "silent.fifo"
    os.mkfifo(fifo)  # nobody writes to it
    big = folder / "sweep_2gib.toml"
    with big.open("wb") as handle:
        handle.truncate(2 << 30)  # sparse: nothing on disk
    out = str(folder / "out")
    cases: dict[str, tuple[list[str], dict[str, str]]] = {}
    for name in texts:
        command = "sweep" if name.startswith("sweep_") else "simulate"
        cases[name] = ([command, str(files[name]), "--out", out], {})
    grid = cases.pop("sweep_grid")[0]
    run = ["simulate", str(ROOT / "scenarios" / "point1d.toml"), "--out", out]
    cases.update(
        {
            "dev_zero": (["simulate", "/dev/zero", "--out", out], {}),
            "log_dt_nan": ([*run, "--log-dt", "nan"], {}),
            "log_dt_1e300": ([*run, "--log-dt", "1e300"], {}),
            "mujoco_gl_bogus": (run, {"MUJOCO_GL": "bogus"}),
            "sweep_dev_zero": (["sweep", "/dev/zero", "--out", out], {}),
            "sweep_2gib": (["sweep", str(big), "--out", out], {}),
            "sweep_workers_0": ([*grid, "--workers", "0"], {}),
            "sweep_scheduler_http": ([*grid, "--scheduler", _http_server()], {}),
            "distribute_dev_zero": (["distribute", "/dev/zero"], {}),
            "distribute_silent_fifo": (["distribute", str(fifo)], {}),
            "distribute_no_file": (["distribute"], {}),
            "bench_duration_1": (["bench", "--duration", "1"], {}),
            "frobnicate": (["frobnicate"], {}),
        }
    )
    for name in problems:
        cases[name] = (["distribute", str(files[name])], {})
    return cases


def _measure(args: list[str], env: dict[str, str]) -> dict[str, object]:
    cli = "from tandem.cli import main; main()"  # what the `tandem` command runs
    command = [sys.executable, "-c", cli, *args]
    start = time.perf_counter()
    process = subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env={**os.environ, **env}
    )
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
        results = {name: _measure(*case) for name, case in _cases(folder).items()}
    met = all(
        r["exit_code"] == 2
        and r["lines"] == 1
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
