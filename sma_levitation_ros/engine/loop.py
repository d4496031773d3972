# Copyright 2026 sma_levitation_ros developers
# SPDX-License-Identifier: Apache-2.0
"""
Running one closed loop over DDS: node processes, the graph, the start, the recording.

:func:`run_loop` takes a :class:`LoopSpec` (what to run, where, for how long) and the
stats to fill; :mod:`.sma_ros` and :mod:`.plate_ros` build the spec of their system.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import random
import socket
import time
from typing import Any, Callable, Mapping, Sequence

from rclpy.node import Node
from std_srvs.srv import Trigger

from .common import RosRunError, RosRunStats
from .processes import NodeProcess, Placement

__all__ = ['LoopSpec', 'COMPOSED', 'run_loop', 'node_commands', 'free_domain_id',
           'history_params', 'call_start', 'check_alive', 'wait_for_graph', 'GRAPH_SETTLE_S']


def history_params(publishes: Mapping[str, Sequence[str]], namespace: str,
                   depth: int) -> str:
    """
    Params-file text giving each node's publishers a history of ``depth`` samples.

    One section per node (``publishes``: node name -> its topics), so that the nodes of
    one process (a composition) each get only their own publishers' keys. The runner
    sets it to the run's length, so its recorder can lose nothing.
    """
    lines = []
    for node, topics in publishes.items():
        if not topics:
            continue
        lines += [f'/**/{node}:', '  ros__parameters:', '    qos_overrides:']
        for topic in topics:
            full = topic if topic.startswith('/') else f'{namespace}/{topic}'
            lines += [f'      {full}:', '        publisher:', f'          depth: {depth}']
    return '\n'.join(lines) + '\n'


#: the domains runs choose from: clear of the default 0 and of the suite's own (120..230)
DOMAINS = range(1, 102)


def domain_in_use(domain: int, participants: int = 10) -> bool:
    """
    Return whether a DDS participant on this machine holds ``domain``.

    Each participant binds its own metatraffic unicast port (RTPS port mapping:
    7400 + 250 domain + 10 + 2 i for participant i) exclusively; a fresh process takes
    the lowest free i, so a run's node processes hold the first ones. A bind that fails
    on any of the first ``participants`` ports means the domain is taken.
    """
    for i in range(participants):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(('', 7400 + 250 * domain + 10 + 2 * i))
            except OSError:
                return True
    return False


def free_domain_id() -> int:
    """
    Pick a domain for this run, at random among :data:`DOMAINS` not in use here.

    Runs side by side on one machine (tests, studies) then do not see each other's nodes;
    when every domain is taken, any one.
    """
    order = list(DOMAINS)
    random.Random(os.getpid() ^ time.monotonic_ns()).shuffle(order)
    return next((d for d in order if not domain_in_use(d)), order[0])


def call_start(node: Node, executor: Any, target: str, timeout: float) -> None:
    """Call ``target``'s ~/start service (std_srvs/Trigger)."""
    client = node.create_client(Trigger, f'{target}/start')
    if not client.wait_for_service(timeout_sec=timeout):
        raise RosRunError(f'{target}: ~/start service did not appear')
    future = client.call_async(Trigger.Request())
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    if not future.done() or not future.result().success:
        raise RosRunError(f'{target} did not start: ' + (
            future.result().message if future.done() else 'no answer to ~/start'))


def check_alive(procs: Sequence[NodeProcess]) -> None:
    """Raise RosRunError naming the first node process that has exited."""
    dead = [p for p in procs if not p.alive()]
    if dead:
        raise RosRunError(f'{dead[0].name} exited ({dead[0].proc.returncode}): '
                          + dead[0].log_tail())


def wait_for_graph(node: Node, executor: Any, procs: Sequence[NodeProcess],
                   need_sub: Mapping[str, int], timeout: float) -> None:
    """
    Until every topic has a publisher and ``need_sub[topic]`` subscribers.

    Counts include the runner's own subscriptions; ``/clock`` needs no publisher yet.
    Names resolve as ``node`` resolves them (its namespace and remappings).

    :raises RosRunError: a node died, or the graph was incomplete after ``timeout`` s.
    """
    need = {node.resolve_topic_name(t): n for t, n in need_sub.items()}
    clock = node.resolve_topic_name('/clock')
    deadline = time.monotonic() + timeout
    while True:
        executor.spin_once(timeout_sec=0.05)
        check_alive(procs)
        no_pub = [t for t in need if t != clock and node.count_publishers(t) < 1]
        few_sub = {t: f'{have} of {n}' for t, n in need.items()
                   if (have := node.count_subscribers(t)) < n}
        if not no_pub and not few_sub:
            return
        if time.monotonic() > deadline:
            raise RosRunError(f'graph incomplete after {timeout:g} s: no publisher of '
                              f'{", ".join(no_pub) or "-"}; subscribers '
                              + (', '.join(f'{t} {c}' for t, c in few_sub.items()) or '-'))


#: wall time (s) between a complete graph and the start, real time: a complete graph
#: (every topic has its publishers and subscribers) does not mean every writer has
#: matched every reader. Nothing waits for a lost real-time sample (its inputs are best
#: effort); this only spares the first samples. In lockstep no wait is needed: its
#: control inputs are transient-local readers of writers that keep the run, so a sample
#: published before a reader matched reaches it when it matches (interfaces.QOS
#: 'control'); before that choice a fixed wait (1 s lost the first command in 3 of 6
#: two-host runs on a loaded machine) stood in for it.
GRAPH_SETTLE_S = {True: 0.0, False: 0.5}
#: the run is drained when no message has arrived for this long (s), or after the max
QUIET_S = 0.3
QUIET_MAX_S = 20.0
#: after the nodes exit, what they sent on the way out is taken in until this quiet (s)
EXIT_QUIET_S = 0.2
EXIT_QUIET_MAX_S = 1.0
#: the recorder runs this much nicer than the nodes (it may lag, the publishers keep the
#: whole run for it; the loop may not): in real time it takes no deadline from them, in
#: lockstep it runs in the time the chain of nodes leaves a core idle
RECORDER_NICENESS = 10


def _lower_priority(increment: int) -> int | None:
    """Make this thread (and the DDS threads it creates next) nicer; the old value."""
    try:
        old = os.getpriority(os.PRIO_PROCESS, 0)
        os.nice(increment)
        return old
    except OSError:  # pragma: no cover - not permitted or not POSIX
        return None


def _restore_priority(old: int | None) -> None:
    if old is not None:
        try:
            os.setpriority(os.PRIO_PROCESS, 0, old)
        except OSError:          # raising priority needs privileges: keep the nicer one
            pass


@dataclass(frozen=True)
class LoopSpec:
    """
    One run of a closed loop as ROS processes, recorded to ``out/bag``.

    Every node process is started with ``-r __ns:=namespace --params-file params_file``;
    in lockstep every node but the simulator also with ``use_sim_time:=true``.
    """

    #: output folder: the bag goes to ``out/bag``, node logs to ``out/logs``
    out: Path
    #: the params file every node reads
    params_file: Path
    #: the namespace of every node and of the runner's recorder
    namespace: str
    #: the simulator's node name (it keeps wall time; the others use sim time in lockstep)
    sim: str
    #: the node executables to start, in order
    nodes: Sequence[str]
    #: per node, the topics it publishes (their history is set to the run's length)
    publishes: Mapping[str, Sequence[str]]
    #: (name, message class) of every topic to record
    topics: Sequence[tuple[str, Any]]
    #: subscribers per topic before the start (see :func:`wait_for_graph`)
    need_sub: Mapping[str, int]
    #: nodes whose ``~/start`` service starts the run, in order
    start: Sequence[str]
    #: a topic the simulator publishes exactly once per sample
    sample_topic: str
    #: samples of a complete lockstep run
    n_samples: int
    #: simulated seconds (real time: the run's wall-clock length)
    duration: float
    #: lockstep (deterministic) or real time
    lockstep: bool
    #: ROS_DOMAIN_ID of the run
    domain: int
    #: seconds to wait for the graph and for each start service
    start_timeout: float
    #: called with the runner's node before the start; may return a callable that ends
    #: the run early when it returns True (e.g. at a touchdown)
    setup: Callable[[Node], Callable[[], bool] | None] | None = None
    #: per node name, a command prefix and environment additions (e.g. ``ip netns exec``
    #: into another network namespace with its own discovery settings); nodes not named
    #: start as the runner's children in its environment
    placement: Mapping[str, Placement] = field(default_factory=dict)
    #: wall time (s) between a complete graph and the start; None: by the mode
    #: (:data:`GRAPH_SETTLE_S`)
    graph_settle_s: float | None = None
    #: nodes of ``nodes`` that run together in one :data:`COMPOSED` process (one
    #: executor, separate Node objects on the same topics); empty: every node its own
    compose: Sequence[str] = ()


#: the executable that runs several nodes in one process (nodes/sma_composed.py)
COMPOSED = 'sma_composed'


def _processes(spec: LoopSpec) -> list[tuple[str, list[str], list[str]]]:
    """(process name, its own arguments, its nodes) of every process of ``spec``, in order."""
    out: list[tuple[str, list[str], list[str]]] = []
    for name in spec.nodes:
        if name not in spec.compose:
            out.append((name, [], [name]))
        elif not any(p[0] == COMPOSED for p in out):
            members = [n for n in spec.nodes if n in spec.compose]
            out.append((COMPOSED, ['--nodes', ','.join(members)], members))
    return out


def node_commands(spec: LoopSpec, history: Path | None = None
                  ) -> list[tuple[str, list[str], list[str]]]:
    """
    Return each process of ``spec``: its executable, ROS arguments and own arguments.

    Namespace and params file; ``use_sim_time`` on every node but the simulator in
    lockstep; with ``history``, that params file is written giving every publisher a
    history of the run's length (:func:`history_params`) and passed too. A composition
    (:attr:`LoopSpec.compose`) is one :data:`COMPOSED` process.
    """
    ros_args = ['-r', f'__ns:={spec.namespace}', '--params-file', str(spec.params_file)]
    if history is not None:
        # /clock exists in lockstep only (an override of an absent endpoint is refused)
        history.write_text(history_params(
            {n: [t for t in spec.publishes[n] if spec.lockstep or t != '/clock']
             for n in spec.nodes}, spec.namespace, spec.n_samples + 100))
        ros_args += ['--params-file', str(history)]
    out = []
    for name, args, members in _processes(spec):
        extra = ['-p', 'use_sim_time:=true'] if spec.lockstep and spec.sim not in members \
            else []
        out.append((name, ros_args + extra, args))
    return out


def run_loop(spec: LoopSpec, stats: RosRunStats) -> None:
    """
    Start the nodes of ``spec`` as processes, record its topics, run, stop.

    Fills ``stats.wall_time_s`` (all of it), ``run_wall_s`` (start service to the last
    sample), ``exit_codes`` and ``recorded``; every process is ended, whatever happens.

    :raises RosRunError: a node died, the graph did not form, the run stalled, or
        ``spec.placement`` names a node that is not in ``spec.nodes``.
    """
    out, namespace, sim, lockstep = spec.out, spec.namespace, spec.sim, spec.lockstep
    nodes, domain, n_samples = spec.nodes, spec.domain, spec.n_samples
    start_timeout = spec.start_timeout
    placement = dict(spec.placement)
    processes = _processes(spec)
    unknown = sorted(set(placement) - {p[0] for p in processes})
    if unknown:
        raise RosRunError(f'placement for nodes not in this run: {unknown}')
    if sim in spec.compose or set(spec.compose) - set(nodes):
        raise RosRunError(f'compose {list(spec.compose)}: only nodes of the run, not {sim}')
    from ..nodes.runtime import make_executor
    from .processes import ros_env, stop_all
    from .recorder import BagRecorder
    import rclpy
    from rclpy.parameter import Parameter

    logs = out / 'logs'
    logs.mkdir(parents=True, exist_ok=True)
    env = ros_env(domain)
    procs: list[NodeProcess] = []
    prev = os.environ.get('ROS_DOMAIN_ID')
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = None
    recorder = None
    executor = None
    old_priority = None
    t_wall = time.monotonic()
    try:
        history = out / 'history.yaml'
        for name, ros_args, args in node_commands(spec, history):
            where = placement.get(name, Placement())
            procs.append(NodeProcess(name, ros_args, {**env, **where.env}, logs,
                                     prefix=where.prefix, args=args))
        # after the nodes started: they keep the normal priority
        old_priority = _lower_priority(RECORDER_NICENESS)
        node = Node(f'{sim}_recorder', namespace=namespace, context=context,
                    parameter_overrides=[Parameter('use_sim_time', value=lockstep)])
        recorder = BagRecorder(node, out / 'bag', spec.topics, depth=n_samples + 100)
        stop_early = spec.setup(node) if spec.setup is not None else None
        executor = make_executor(context)
        executor.add_node(node)
        wait_for_graph(node, executor, procs, spec.need_sub, start_timeout)
        settle = GRAPH_SETTLE_S[lockstep] if spec.graph_settle_s is None \
            else spec.graph_settle_s
        settled = time.monotonic() + settle
        while time.monotonic() < settled:
            executor.spin_once(timeout_sec=0.05)
            check_alive(procs)
        for target in spec.start:
            call_start(node, executor, target, start_timeout)
        counted = node.resolve_topic_name(spec.sample_topic)
        t_started = stats.started_monotonic_s = time.monotonic()

        def finished() -> bool:
            if stop_early is not None and stop_early():
                return True
            if lockstep:       # one sample per period, counted
                return recorder.counts[counted] >= n_samples
            return time.monotonic() - t_started > spec.duration + 0.3   # the sim stops itself
        stall_limit = 15.0 + (0.0 if lockstep else spec.duration)
        last_count, last_progress = -1, time.monotonic()
        next_check = 0.0
        while not finished():
            executor.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            if now < next_check:          # keep the recorder's loop light
                continue
            next_check = now + 0.25
            check_alive(procs)
            count = recorder.counts[counted]
            if count != last_count:
                last_count, last_progress = count, now
            elif now - last_progress > stall_limit:
                raise RosRunError(f'run stalled: no sample for {stall_limit:g} s at '
                                  f'{count} of {n_samples} samples')
        # drain: until nothing new arrives for a while (a loaded recorder lags), at most
        # QUIET_MAX_S (the simulator publishes its final status as it stops). In lockstep
        # also until every per-sample topic has the whole run: a sample a slow recorder dropped is
        # repaired only at the writer's next heartbeat, seconds later (measured: a run
        # recorded under coverage ended with 473 of 1001 joint_states).
        t_end = stats.last_sample_monotonic_s = time.monotonic()
        stats.run_wall_s = t_end - t_started

        def complete() -> bool:
            if not lockstep:
                return True
            have = recorder.counts[counted]      # samples the simulator published
            return not any(0 < c < have - 1 for t, c in recorder.counts.items()
                           if t not in ('/diagnostics', '/clock'))
        _drain(executor, recorder, QUIET_S, QUIET_MAX_S, at_least=0.2, ready=complete)
        stats.wall_time_s = time.monotonic() - t_wall
    finally:
        # the recorder takes what the nodes send on their way out (0 V, final
        # diagnostics) while they exit, and after, until quiet
        poll = (None if recorder is None or executor is None
                else lambda: executor.spin_once(timeout_sec=0.02))
        stats.exit_codes = stop_all(procs, poll=poll)
        if recorder is not None:
            if executor is not None:
                _drain(executor, recorder)
            recorder.close()                # takes what DDS acknowledged but not yet handed over
            stats.recorded = dict(recorder.counts)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        _restore_priority(old_priority)
        if prev is None:
            os.environ.pop('ROS_DOMAIN_ID', None)
        else:
            os.environ['ROS_DOMAIN_ID'] = prev


def _drain(executor: Any, recorder: Any, quiet: float = EXIT_QUIET_S,
           limit: float = EXIT_QUIET_MAX_S, *, at_least: float = 0.0,
           ready: Callable[[], bool] | None = None) -> None:
    """
    Spin the recorder until no message arrived for ``quiet`` s, at most ``limit`` s.

    It also spins for ``at_least`` s, and until ``ready()`` holds (if given).
    """
    start = last = time.monotonic()
    total = sum(recorder.counts.values())
    while True:
        executor.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        n = sum(recorder.counts.values())
        if n != total:
            total, last = n, now
        if now - start > limit:
            return
        if (now - last > quiet and now - start > at_least
                and (ready is None or ready())):
            return
