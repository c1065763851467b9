"""Temporary lockstep trace (session 10): with SAR_TRACE_DIR set, the sim, SLAM and explorer
nodes write per-step monotonic times. Installed by putting this directory first on
PYTHONPATH; patches the node classes after import, so it applies to any tree unchanged."""
import os
import sys
import time

_DIR = os.environ.get("SAR_TRACE_DIR")
_files = {}


def _out(name):
    f = _files.get(name)
    if f is None:
        f = _files[name] = open(f"{_DIR}/{name}.txt", "a", buffering=1)
    return f


def _patch_sim(mod, cls):
    step0, ack0 = cls._step, cls._on_ack

    def _step(self):
        t0 = time.monotonic()
        step0(self)
        r = self.last_result
        _out("sim").write(f"step {r.step if r else -1} {t0} {time.monotonic()}\n")

    def _on_ack(self, msg):
        t = time.monotonic()
        node, stamp_ns = mod.step_ack_of(msg)
        ack0(self, msg)
        _out("sim").write(f"ack {round(stamp_ns / 1e8)} {node} {t}\n")
    cls._step, cls._on_ack = _step, _on_ack


class _AckClock:
    def __init__(self, pub):
        self.pub, self.t = pub, None

    def publish(self, msg):
        self.pub.publish(msg)
        self.t = time.monotonic()

    def __getattr__(self, k):
        return getattr(self.pub, k)


def _patch_slam(mod, cls):
    on_scan0 = cls.on_scan

    def on_scan(self, msg):
        if not isinstance(self.ack_pub, _AckClock) and self.ack_pub is not None:
            self.ack_pub = _AckClock(self.ack_pub)
        t0 = time.monotonic()
        n0 = self.filter.n_updates if self.filter is not None else 0
        self.ack_pub.t = None
        on_scan0(self, msg)
        t2 = time.monotonic()
        n1 = self.filter.n_updates if self.filter is not None else 0
        from sar_common.messages import scan_of
        k = round(scan_of(msg).stamp_ns / 1e8)
        _out(f"{self.get_namespace().strip('/')}_slam").write(
            f"scan {k} {t0} {self.ack_pub.t or t2} {t2} {n1 - n0}\n")
    cls.on_scan = on_scan


def _patch_explore(mod, cls):
    on_pose0 = cls.on_pose

    def on_pose(self, msg):
        if not isinstance(self.ack_pub, _AckClock) and self.ack_pub is not None:
            self.ack_pub = _AckClock(self.ack_pub)
        self.ack_pub.t = None
        t0 = time.monotonic()
        on_pose0(self, msg)
        t2 = time.monotonic()
        _out(f"{self.get_namespace().strip('/')}_explore").write(
            f"pose {t0} {t2} {self.ack_pub.t or t2}\n")
    cls.on_pose = on_pose


_PATCHES = {"SimNode": _patch_sim, "SlamNode": _patch_slam, "ExploreNode": _patch_explore}


def _hook(cls, **kw):
    f = _PATCHES.get(cls.__name__)
    if f is not None:
        f(sys.modules[cls.__module__], cls)


if _DIR:
    import rclpy.node
    rclpy.node.Node.__init_subclass__ = classmethod(_hook)
