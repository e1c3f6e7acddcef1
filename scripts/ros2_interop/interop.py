"""The ROS 2 sink against an independent DDS implementation.

Run by scripts/ros2_interop.sh inside a private network namespace (it is
never meant for the host's interfaces: DDS discovers peers by multicast).

    interop.py BIN WORKDIR

Starts `BIN serve` with the motor bridge enabled (random token, a fresh
SQLite journal), subscribes with Eclipse Cyclone DDS to the ROS 2 topic as
ros2_control's forward_command_controller would (`std_msgs/msg/
Float64MultiArray` on `rt/<topic>`), starts `BIN bridge --sink ros2:///...`,
runs one execution over HTTP, stops the bridge with SIGTERM, and checks
that the subscriber received exactly: the startup safe set-point, every
journalled frame of the execution (values equal, in order), and the
shutdown safe set-point last; each with an empty layout.
"""

import json
import os
import re
import secrets
import signal
import sqlite3
import struct
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, sequence, uint32
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

TOPIC = "/tension_controller/commands"
DOMAIN = 42
RIG = "ros2-rig"
SAFE = [5.0, 5.0, 5.0, 5.0, 5.0, 5.0]
TARGET = [12.5, 0.1, 250.0, 33.333333, 499.9, 7.0]
EXECUTION = {"rig": RIG, "tension": TARGET, "ramp": 0.4, "hold": 0.4, "release": 0.4,
             "rate_hz": 500}
# The journal's frame record: seq u64, t f64, phase u8, six f64 tensions.
RECORD = struct.Struct("<QdB6d")


# std_msgs' types as every ROS 2 middleware names them on DDS. Field order
# and types are the .msg files': CDR has no tags, a mismatch would misread.
@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: uint32
    stride: uint32


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float64]


def fail(what):
    sys.exit(f"FAIL: {what}")


def wait_for(what, check, within, every=0.02):
    deadline = time.monotonic() + within
    while True:
        got = check()
        if got:
            return got
        if time.monotonic() > deadline:
            fail(f"timed out after {within} s waiting for {what}")
        time.sleep(every)


class Api:
    def __init__(self, base, token):
        self.base, self.token = base, token

    def call(self, method, path, body=None):
        req = urllib.request.Request(
            self.base + path, method=method,
            data=None if body is None else json.dumps(body).encode(),
            headers={"Authorization": f"Bearer {self.token}", "Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                return r.status, json.load(r)
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read() or b"null")


def events(path):
    """The bridge's JSON event lines so far."""
    out = []
    with open(path) as f:
        for line in f:
            if line.startswith("{"):
                try:
                    out.append(json.loads(line))
                except json.JSONDecodeError:
                    pass  # a line still being written
    return out


def main():
    binary, work = sys.argv[1], sys.argv[2]
    token = secrets.token_hex(16)
    journal = os.path.join(work, "journal.sqlite3")
    server_log = open(os.path.join(work, "server.log"), "w")
    bridge_log_path = os.path.join(work, "bridge.log")
    env = dict(os.environ, MUSCULOPLAN_BRIDGE_TOKEN=token, MUSCULOPLAN_LISTEN="127.0.0.1:0",
               RUST_LOG="info")
    children = []
    try:
        t0 = time.monotonic()
        server = subprocess.Popen([binary, "serve", "--journal", journal], env=env,
                                  stdout=server_log, stderr=subprocess.STDOUT)
        children.append(server)

        def address():
            if server.poll() is not None:
                fail(f"server exited with {server.returncode}")
            m = re.search(r"addr=(127\.0\.0\.1:\d+)", open(server_log.name).read())
            return m and m.group(1)

        addr = wait_for("the server's address", address, 30)
        api = Api(f"http://{addr}", token)

        # The subscriber first: reliable, transient-local (it gets the
        # set-point published before it matched), and keep-all so that no
        # sample is overwritten in its cache before it is taken.
        qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)),
                  Policy.Durability.TransientLocal, Policy.History.KeepAll)
        participant = DomainParticipant(DOMAIN)
        topic = Topic(participant, "rt" + TOPIC, Float64MultiArray, qos=qos)
        reader = DataReader(participant, topic, qos=qos)
        received = []

        def take():
            # The writer's departure arrives as an invalid sample (no data).
            received.extend(s for s in reader.take(N=10_000) if isinstance(s, Float64MultiArray))
            return received

        bridge = subprocess.Popen(
            [binary, "bridge", "--server", f"ws://{addr}", "--rig", RIG,
             "--sink", f"ros2://{TOPIC}?domain={DOMAIN}",
             "--safe-tension", ",".join(map(str, SAFE)), "--v-max", "500",
             # Shared CI cores stall processes for hundreds of ms: neither the
             # watchdog nor the bridge's slew budget may step in here.
             "--watchdog-ms", "2000", "--slew", "1000000"],
            env=dict(env, RUST_LOG="warn"), stdout=subprocess.DEVNULL,
            stderr=open(bridge_log_path, "w"))
        children.append(bridge)

        def connected():
            if bridge.poll() is not None:
                fail(f"bridge exited with {bridge.returncode}")
            return any(e["event"] == "connected" for e in events(bridge_log_path))

        wait_for("the bridge to connect", connected, 30)
        wait_for("the startup set-point over DDS", take, 30)
        t_discovered = time.monotonic()

        code, st = api.call("POST", "/v1/executions", EXECUTION)
        if code != 201:
            fail(f"POST /v1/executions answered {code}: {st}")
        eid = st["id"]

        def terminal():
            take()
            code, s = api.call("GET", f"/v1/executions/{eid}")
            return s if s["state"] in ("completed", "stopped", "aborted") else None

        end = wait_for(f"execution {eid} to end", terminal, 60)
        if end["state"] != "completed":
            fail(f"execution {eid} ended {end['state']}: {end.get('reason')}")
        receipt = wait_for("the bridge's execution event", lambda: next(
            (e for e in events(bridge_log_path) if e["event"] == "execution"
             and e.get("id") == eid and "frames" in e), None), 10)
        # The jitter buffer writes the last set-points up to its delay after
        # they arrive; a shutdown before then would (rightly) discard them
        # for the safe set-point.
        wait_for("the sink to write the execution's last set-point",
                 lambda: len(take()) >= 1 + end["frames_sent"], 10)
        t_executed = time.monotonic()

        bridge.send_signal(signal.SIGTERM)
        if bridge.wait(timeout=30) != 0:
            fail(f"bridge exited with {bridge.returncode} after SIGTERM")
        summary = next(e for e in events(bridge_log_path) if e["event"] == "summary")
        # The bridge exits once every matched subscriber has acknowledged its
        # last sample: it is in the reader's cache now.
        take()
        server.send_signal(signal.SIGTERM)
        if server.wait(timeout=30) != 0:
            fail(f"server exited with {server.returncode} after SIGTERM")

        db = sqlite3.connect(journal)
        frames = [f for (blob,) in db.execute(
            "SELECT data FROM frames WHERE execution = ? ORDER BY first_seq", (eid,))
            for f in RECORD.iter_unpack(blob)]
        sent = db.execute("SELECT frames_sent FROM executions WHERE id = ?", (eid,)).fetchone()[0]
        if not frames or len(frames) != sent:
            fail(f"the journal holds {len(frames)} frames of execution {eid}, which sent {sent}")
        if [f[0] for f in frames] != list(range(frames[0][0], frames[0][0] + len(frames))):
            fail("the journal's frames are not consecutive")
        journalled = [list(f[3:]) for f in frames]

        got = [s.data for s in received]
        layouts = {(len(s.layout.dim), s.layout.data_offset) for s in received}
        if layouts != {(0, 0)}:
            fail(f"layouts other than the empty one: {layouts}")
        want = [SAFE] + journalled + [SAFE]
        stats = summary["sink"]
        print(f"  journal: {len(journalled)} frames of execution {eid}; bridge: "
              f"{receipt['frames']}, sink {stats}")
        print(f"  subscriber (Cyclone DDS): {len(got)} samples")
        if receipt["frames"]["dropped"] or receipt["frames"]["limited"]:
            fail(f"the bridge dropped or limited frames: {receipt['frames']}")
        if stats["dropped"] or stats["errors"] or stats["written"] != len(want):
            fail(f"the sink wrote {stats['written']} of {len(want)} set-points: {stats}")
        if got != want:
            first = next((i for i, (a, b) in enumerate(zip(got, want)) if a != b),
                         min(len(got), len(want)))
            fail(f"received {len(got)} samples, expected {len(want)}; first difference at "
                 f"{first}: got {got[first:first + 1]}, expected {want[first:first + 1]}")
        print(f"  every frame received, equal to the journal, in order, the safe set-point last")
        print(f"  timings: server up and DDS discovery {t_discovered - t0:.2f} s, execution "
              f"{t_executed - t_discovered:.2f} s "
              f"({len(journalled) / (t_executed - t_discovered):.0f} frames/s delivered)")
    finally:
        for p in children:
            if p.poll() is None:
                p.kill()
                p.wait()


if __name__ == "__main__":
    main()
