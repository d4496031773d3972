# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Where a ros-engine sample's CPU goes, per process (``python benchmarks/profile_loop.py``).

Runs one lockstep loop through the runner (recorder included) with every node process
and the runner under cProfile on the thread-CPU clock (``time.thread_time``: waiting
costs nothing, the DDS threads are counted apart), and prints per process the CPU
microseconds per sample, split into:

- ``receive``: the executor's own C++ work on the main thread (take, deserialize,
  dispatch) plus the middleware's threads (process CPU minus main-thread CPU);
- ``publish``: ``Publisher.publish`` (serialize, write);
- ``convert``: message reading and writing (``nodes/messages.py``, ``nodes/stamps.py``);
- ``clock``: rclpy's ``/clock`` handling under ``use_sim_time`` (``TimeSource``);
- ``recorder``: the bag writer's callbacks (runner only);
- ``node``: everything else the node's callbacks do (its own work).

Options: ``--system sma|plate``, ``--duration S`` (simulated), ``--compose``,
``--out DIR`` (profiles and profile.json). Not a test: timings depend on the machine.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import pstats
import sys
import tempfile
import time
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from run import cpu_seconds  # noqa: E402 - benchmarks/run.py, beside this script

#: installed as sitecustomize.py in every process of the run
SITECUSTOMIZE = """
import atexit, cProfile, json, os, sys, time
_dir = os.environ.get('SMA_PROFILE_DIR')
if _dir:
    _prof = cProfile.Profile(time.thread_time)
    _prof.enable()

    def _dump():
        _prof.disable()
        argv = [a for a in sys.argv if a]
        name = os.path.basename(argv[0]).removesuffix('.py') if argv else 'python'
        base = os.path.join(_dir, f'{name}.{os.getpid()}')
        _prof.dump_stats(base + '.prof')
        with open(base + '.json', 'w') as f:
            json.dump({'name': name, 'pid': os.getpid(), 'process_s': time.process_time(),
                       'thread_s': time.thread_time()}, f)
    atexit.register(_dump)
"""


def children() -> list[int]:
    """Return the pids of this process's children."""
    pids: list[int] = []
    for task in Path('/proc/self/task').iterdir():
        try:
            pids += [int(p) for p in (task / 'children').read_text().split()]
        except OSError:
            pass
    return pids


def categorize(prof: Path) -> dict[str, float]:
    """Thread-CPU seconds of one profile, by category (see the module docstring)."""
    st = pstats.Stats(str(prof))
    raw: Any = st.stats          # type: ignore[attr-defined]

    def cum(pred: Any) -> float:
        # cumulative time of the outermost matching frames (not counted twice)
        out = 0.0
        for func, (_, _, _, ct, callers) in raw.items():
            if not pred(func):
                continue
            outer = sum(c[3] for caller, c in callers.items() if not pred(caller))
            out += outer if callers else ct
        return out

    def is_publish(f: tuple[str, int, str]) -> bool:
        return f[0].endswith('rclpy/publisher.py') and f[2] == 'publish'

    def is_convert(f: tuple[str, int, str]) -> bool:
        return f[0].endswith(('nodes/messages.py', 'nodes/stamps.py'))

    def is_clock(f: tuple[str, int, str]) -> bool:
        return f[0].endswith('rclpy/time_source.py')

    def is_recorder(f: tuple[str, int, str]) -> bool:
        return f[0].endswith('engine/recorder.py') and f[2] in ('cb', 'flush')

    def is_spin(f: tuple[str, int, str]) -> bool:
        return f[0] == '~' and 'spin_once' in f[2]

    spin_self = sum(tt for f, (_, _, tt, _, _) in raw.items() if is_spin(f))
    spin_cum = sum(v[3] for f, v in raw.items() if is_spin(f))
    out = {'publish': cum(is_publish), 'convert': cum(is_convert), 'clock': cum(is_clock),
           'recorder': cum(is_recorder), 'executor': spin_self}
    # the callbacks all run inside spin_once: start-up (imports, parameters) is left out
    out['node'] = max(0.0, spin_cum - sum(out.values()))
    out['spin_total'] = spin_cum
    return out


def main(argv: list[str] | None = None) -> int:
    """Command line."""
    p = argparse.ArgumentParser(description=__doc__.strip().split('\n\n')[0])
    p.add_argument('--system', choices=('sma', 'plate'), default='sma')
    p.add_argument('--duration', type=float, default=4.0)
    p.add_argument('--compose', action='store_true')
    p.add_argument('--out', type=Path, default=Path('out/profile'))
    a = p.parse_args(argv)
    if not 0.0 < a.duration <= 600.0:
        p.error('--duration must be in (0, 600] s')
    a.out.mkdir(parents=True, exist_ok=True)
    prof_dir = Path(tempfile.mkdtemp(prefix='prof.', dir=a.out))
    site = prof_dir / 'site'
    site.mkdir()
    (site / 'sitecustomize.py').write_text(SITECUSTOMIZE)
    os.environ['SMA_PROFILE_DIR'] = str(prof_dir)
    os.environ['PYTHONPATH'] = os.pathsep.join(
        [str(site)] + [q for q in os.environ.get('PYTHONPATH', '').split(os.pathsep) if q])

    import cProfile
    from sma_levitation_ros.engine import loop

    marks: dict[str, Any] = {}
    call_start, drain = loop.call_start, loop._drain

    def start_and_mark(*args: Any, **kw: Any) -> None:
        call_start(*args, **kw)
        marks['start'] = (time.monotonic(), {pid: cpu_seconds(pid) for pid in children()},
                          time.process_time())

    def drain_and_mark(*args: Any, **kw: Any) -> None:
        if 'end' not in marks:
            marks['end'] = (time.monotonic(), {pid: cpu_seconds(pid) for pid in children()},
                            time.process_time())
        drain(*args, **kw)
    loop.call_start, loop._drain = start_and_mark, drain_and_mark   # type: ignore

    runner = cProfile.Profile(time.thread_time)
    out_run = a.out / f'run-{a.system}'
    if out_run.exists():
        import shutil
        shutil.rmtree(out_run)
    runner.enable()
    if a.system == 'sma':
        from sma_levitation_ros.engine.sma_ros import run_sma_ros
        from sma_levitation_ros.sma.config import load_sma_config
        _, stats = run_sma_ros(load_sma_config(), 'step:40', 'smc', a.duration, out_run,
                               **({'compose': True} if a.compose else {}))
    else:
        from sma_levitation_ros.engine.plate_ros import run_plate_ros
        from sma_levitation_ros.levitation.config import load_plate_config
        _, stats = run_plate_ros(load_plate_config(), 'modal-lqr', None, a.duration, out_run,
                                 **({'compose': True} if a.compose else {}))
    runner.disable()
    runner.dump_stats(str(prof_dir / 'runner.prof'))
    samples = stats.samples
    t0, cpu0, self0 = marks['start']
    t1, cpu1, self1 = marks['end']
    # one node process per pid; the profile of each names its module
    names = {}
    for js in prof_dir.glob('*.json'):
        info = json.loads(js.read_text())
        names[info['pid']] = (info, js.with_suffix('.prof'))
    rows: dict[str, dict[str, float]] = {}
    for pid, c1 in cpu1.items():
        if pid not in names or pid not in cpu0:
            continue
        info, prof = names[pid]
        cat = categorize(prof)
        scale = 1e6 / max(samples, 1)
        run_cpu = c1 - cpu0[pid]
        row = {k: v * scale for k, v in cat.items() if k != 'spin_total'}
        # the middleware's threads: the run's process CPU beyond the main thread's
        row['receive'] = (row.pop('executor')
                          + max(0.0, run_cpu - cat['spin_total']) * scale)
        row['run_cpu_us_per_sample'] = run_cpu * scale
        rows[info['name']] = row
    cat = categorize(prof_dir / 'runner.prof')
    scale = 1e6 / max(samples, 1)
    row = {k: v * scale for k, v in cat.items() if k != 'spin_total'}
    row['receive'] = row.pop('executor')
    row['run_cpu_us_per_sample'] = (self1 - self0) * scale
    rows['runner (recorder)'] = row
    result = {'system': a.system, 'compose': a.compose, 'samples': samples,
              'run_wall_s': t1 - t0, 'sim_s_per_wall_s': a.duration / (t1 - t0),
              'wall_time_s': stats.wall_time_s, 'per_process_us_per_sample': rows}
    (a.out / 'profile.json').write_text(json.dumps(result, indent=2) + '\n')
    cols = ('run_cpu_us_per_sample', 'receive', 'publish', 'convert', 'clock', 'recorder',
            'node')
    print(f'{a.system}{" composed" if a.compose else ""}: {samples} samples, '
          f'{result["sim_s_per_wall_s"]:.2f} sim s per wall s, whole run '
          f'{stats.wall_time_s:.1f} s wall')
    print(f'{"process":<20}' + ''.join(f'{c.replace("_us_per_sample", ""):>10}' for c in cols)
          + '   (CPU us per sample; profiled, so slower than unprofiled)')
    for name, r in rows.items():
        print(f'{name:<20}' + ''.join(f'{r.get(c, 0.0):10.0f}' for c in cols))
    print(f'written: {a.out / "profile.json"}; profiles in {prof_dir}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
