"""`./sar bench mission`'s measuring parts: peak RSS from /proc, summed over a launcher's
children, and the steady real-time factor from mission-status samples."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import types

from sar_bringup.experiments.bench_mission import (
    MemorySampler,
    add_arguments,
    cpu_seconds,
    main,
    vm_hwm_kb,
)
from sar_common.cli_errors import OneLineParser


def test_vm_hwm_of_this_process_and_of_a_gone_one():
    assert vm_hwm_kb(os.getpid()) > 1000   # a Python interpreter holds more than 1 MB
    assert vm_hwm_kb(2 ** 22 + 12345) == 0


def test_sampler_sums_children_and_keeps_their_peaks():
    # A child that allocates ~40 MB, then waits for us to read it.
    child = subprocess.Popen([sys.executable, "-c",
                              "import sys; b = bytearray(40 * 2**20); b[::4096] = b'x' * "
                              "len(b[::4096]); print('ready', flush=True); sys.stdin.read()"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        launcher = types.SimpleNamespace(pids=lambda: {"node": child.pid})
        sampler = MemorySampler()
        status = types.SimpleNamespace(state="running", elapsed=1.0)
        sampler(launcher, status)
        assert sampler.total_mb() > 40.0
        peak = sampler.total_mb()
    finally:
        child.communicate("")
    sampler(types.SimpleNamespace(pids=dict), None)   # the process is gone: peak kept
    assert sampler.total_mb() == peak
    assert math.isnan(sampler.steady_rtf())           # a single sample gives no rate
    sampler.samples = [(10.0, 0.0), (20.0, 5.0)]
    assert sampler.steady_rtf() == 0.5


def test_bad_robot_list_is_one_line_exit_2(capsys):
    parser = OneLineParser(prog="sar bench mission")
    add_arguments(parser)
    assert main(parser.parse_args(["--robots", "1,x"])) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--robots" in err[0]
    assert main(parser.parse_args(["--robots", "0"])) == 2


def test_cpu_per_sim_second_per_role_from_proc():
    child = subprocess.Popen([sys.executable, "-c",
                              "import sys, time\nprint('ready', flush=True)\n"
                              "t = time.process_time()\n"
                              "while time.process_time() - t < 0.5: pass\n"
                              "print('done', flush=True); sys.stdin.read()"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "ready"
        launcher = types.SimpleNamespace(pids=lambda: {"r1/slam": child.pid})
        sampler = MemorySampler()
        sampler(launcher, types.SimpleNamespace(state="running", elapsed=0.0))
        assert child.stdout.readline().strip() == "done"
        sampler(launcher, types.SimpleNamespace(state="running", elapsed=2.0))
    finally:
        child.communicate("")
    assert cpu_seconds(2 ** 22 + 12345) is None
    cpu = sampler.cpu_per_sim_second()
    assert set(cpu) == {"slam"}                      # robots' nodes are summed per role
    assert 0.15 <= cpu["slam"] <= 0.6                # ~0.5 CPU s over 2 sim s


def test_core_bench_reports_components_and_refuses_bad_input(capsys):
    import json

    from sar_bringup.experiments import bench_core

    parser = OneLineParser(prog="sar bench core")
    bench_core.add_arguments(parser)
    assert bench_core.main(parser.parse_args(["--repeat", "0"])) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert bench_core.main(parser.parse_args(["--robots", "1", "--sim-seconds", "1",
                                              "--repeat", "1", "--size", "10",
                                              "--particles", "5"])) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    r = out["robots"]["1"]
    assert r["sim_seconds"] == 1.0 and r["real_time_factor"] > 0
    # the components' CPU is part of the process's CPU
    assert set(r["components_cpu_s"]) >= {"simulator", "slam", "explorer"}
    assert sum(r["components_cpu_s"].values()) <= r["cpu_seconds"] + 0.05


def test_core_bench_breakdown_times_the_parts_and_unwraps_them(capsys):
    import json

    from sar_bringup.experiments import bench_core
    from sar_explore import explorer
    from sar_slam import particle_filter

    before = (particle_filter.ParticleFilterSlam.__dict__["_update"], explorer.wavefront)
    parser = OneLineParser(prog="sar bench core")
    bench_core.add_arguments(parser)
    assert bench_core.main(parser.parse_args(["--robots", "1", "--sim-seconds", "2",
                                              "--repeat", "1", "--size", "10",
                                              "--particles", "5", "--breakdown"])) == 0
    r = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["robots"]["1"]
    parts = r["breakdown_cpu_s"]
    assert list(parts) == [label for label, _, _ in bench_core.BREAKDOWN]
    # a part is inside its component: SLAM's estimates within SLAM, casting within the
    # simulator (2 sim s are too short for a filter update after the first scan's)
    assert 0 < parts["slam: pose estimate of every scan"] <= r["components_cpu_s"]["slam"] + 0.01
    assert 0 < parts["simulator: ray casting"] <= r["components_cpu_s"]["simulator"] + 0.01
    assert parts["explorer: Explorer.step"] > 0
    # the wrappers are gone afterwards
    assert (particle_filter.ParticleFilterSlam.__dict__["_update"], explorer.wavefront) == before
