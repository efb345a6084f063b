#!/usr/bin/env python3
"""A hostile LCM client for deepbin (issue 27), written with PyPI's ``lcm`` and the generated
types of ``deepbin.lcmtypes``, not with the project's C++ code. It listens on a run's LCM URL,
overhears the real messages and publishes, on the run's own channels:

- crafted well-formed messages of every type (pile states, candidates, actions, step results,
  simulator infos) with extreme but finite values (an item at x = 1e250 m, 1e300 rewards,
  64 items in one spot, ids far out of the catalog), non-finite ones, and counts that lie
  (negative, huge, not matching the payload);
- duplicated and reordered copies of real messages it has overheard;
- junk: real messages with flipped bytes, truncated or extended ones, random bytes (some
  behind a valid type fingerprint).

In ``--mode exact`` (the default; the ctest test_hostile_traffic.py) nothing it sends that
decodes carries a live header (a real worker's latest step or one it may reach: a later step
of its episode or of the next, and on pile states any later episode, which is how a restarted
simulator looks): crafted messages name unknown workers, steps older than the latest one seen
on the bus, or (but on pile states) episodes far beyond it; half of them are plain (valid
content, so that they get past validation to what a consumer does with their header), half
extreme; flipped copies that still decode with a live header are withheld, and only exact
copies of real messages keep their header. A run
under it must end with the same numbers as a clean one. ``--mode junk`` flips bytes anywhere
(also into live headers, which LCM cannot tell from real ones: docs/threat_model.md) and
sends random bytes: a run must survive it, its numbers may change.

Usage (build/venv's Python, PYTHONPATH=build/python):
  hostile_traffic.py publish --lcm-url URL [--mode exact|junk] [--rate N] [--seconds S]
                     [--no-extreme-state] [--stats FILE] [--seed S]
      publishes until SIGINT/SIGTERM (or S seconds), then writes what it sent to FILE (JSON).
  hostile_traffic.py evals [--evals 10] [--episodes 20] [--policy greedy_highest] [--seed 1]
                     [--workers 1] [--rate N] [--mode junk] [--extreme-state] [--out DIR] [--build DIR]
      the issue's check: that many evaluations (build/apps/deepbin eval), each under its own
      publisher on its own URL; prints each one's episodes and exits 1 unless all finished.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
import math
import os
import random
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import lcm

from deepbin import lcmtypes
from deepbin.lcmtypes import (grasp_action_t, grasp_candidate_t, grasp_candidates_t, item_pose_t, pile_state_t,
                              sim_info_t, step_result_t)

CHANNELS = {  # channel -> type, as src/transport/messages.hpp names them
    "DEEPBIN_PILE_STATE": pile_state_t,
    "DEEPBIN_CANDIDATES": grasp_candidates_t,
    "DEEPBIN_ACTION": grasp_action_t,
    "DEEPBIN_STEP_RESULT": step_result_t,
    "DEEPBIN_SIM_INFO": sim_info_t,
}
assert set(CHANNELS) == set(lcmtypes.CHANNEL_TYPES), "the run's channels changed: update CHANNELS"

INT32 = (-2**31, 2**31 - 1)
INT64 = (-2**63, 2**63 - 1)
EXTREME_DOUBLES = [1e250, -1e250, 1e300, -1.7976931348623157e308, 1.7976931348623157e308, 5e-324, -5e-324,
                   1e-300, 1e20, -1e20, 0.0, -0.0]
NON_FINITE = [math.nan, math.inf, -math.inf]
# Byte offsets of the counts that may lie (fingerprint 8 bytes, then the fields in order).
COUNT_OFFSETS = {"DEEPBIN_PILE_STATE": 40, "DEEPBIN_CANDIDATES": 32, "DEEPBIN_STEP_RESULT": 46, "DEEPBIN_SIM_INFO": 60}


def now_us() -> int:
    return int(time.time() * 1e6)


class Bus:
    """What has been overheard: recent real messages per channel, the live keys of every real
    worker, the catalog hash. Our own messages (recognized by digest) are never taken as real."""

    def __init__(self, url: str, rng: random.Random):
        self.lc = lcm.LCM(url)
        self.rng = rng
        self.recent = {channel: collections.deque(maxlen=300) for channel in CHANNELS}
        self.latest_key: dict[int, tuple[int, int]] = {}  # real worker -> highest (episode, step) seen
        self.catalog_hash: int | None = None
        self.real_received = collections.Counter()
        self._ours: collections.deque = collections.deque()
        self._ours_set: set = set()
        for channel in CHANNELS:
            self.lc.subscribe(channel, self._on_message)

    def mark_ours(self, data: bytes) -> None:
        digest = hashlib.blake2b(data, digest_size=16).digest()
        self._ours.append(digest)
        self._ours_set.add(digest)
        while len(self._ours) > 200000:
            self._ours_set.discard(self._ours.popleft())

    def _on_message(self, channel: str, data: bytes) -> None:
        if hashlib.blake2b(data, digest_size=16).digest() in self._ours_set:
            return
        try:
            message = CHANNELS[channel].decode(data)
        except Exception:  # someone else's junk (another hostile client): not real either
            return
        self.real_received[channel] += 1
        self.recent[channel].append(data)
        key = (message.episode_id, message.step_index)
        worker = message.worker_id
        # (Not from candidates: the planner answers every state, also ours for unknown workers.)
        if channel != "DEEPBIN_CANDIDATES" and key > self.latest_key.get(worker, (-2**63, -2**31)):
            self.latest_key[worker] = key
        if isinstance(message, pile_state_t):
            self.catalog_hash = message.catalog_hash

    def pump(self, seconds: float) -> None:
        """Handles what has arrived (up to 1 000 messages), then what arrives within `seconds`."""
        try:
            for _ in range(1000):
                if self.lc.handle_timeout(0) <= 0:
                    break
            end = time.monotonic() + seconds
            while (left := end - time.monotonic()) > 0:
                self.lc.handle_timeout(max(1, int(left * 1000)))
        except OSError:  # select() interrupted by SIGINT/SIGTERM: the caller sees its stop flag
            pass

    def live(self, channel: str, worker: int, key: tuple[int, int]) -> bool:
        """Whether a message of `worker` with `key` on `channel` could be taken for a real one:
        a real worker's latest step or one it may reach: any later step of its episode or of the
        next; on pile states any later episode too (a restarted simulator's new episode)."""
        latest = self.latest_key.get(worker)
        if latest is None or key < latest:
            return False
        return channel in ("DEEPBIN_PILE_STATE", "DEEPBIN_SIM_INFO") or key[0] <= latest[0] + 1

    def stale_key(self, worker: int) -> tuple[int, int]:
        """A step of `worker` strictly older than the latest seen, with a step index of at least
        1 (an old episode start kept coming could pass for a restarted simulator)."""
        episode, step = self.latest_key[worker]
        choices = []
        if step >= 2:
            choices.append((episode, self.rng.randrange(1, step)))
        if episode >= 1:
            choices.append((self.rng.randrange(0, episode), self.rng.randrange(1, 40)))
        choices.append((self.rng.choice([-1, -2, INT64[0]]), self.rng.randrange(1, 40)))
        return self.rng.choice(choices)


class Publisher:
    def __init__(self, url: str, mode: str, rate: float, extreme_state: bool, seed: int):
        self.rng = random.Random(seed)
        self.bus = Bus(url, self.rng)
        self.mode = mode
        self.rate = rate
        self.extreme_state = extreme_state
        self.sent = collections.Counter()  # kind -> messages
        self.per_channel = collections.Counter()
        self.withheld = 0
        self.extreme_sent = 0
        self._stop = False

    # --- headers ------------------------------------------------------------------------------
    def header(self, channel: str) -> tuple[int, int, int]:
        """(worker, episode, step) that no real worker would take for a live step: an unknown
        worker, or a real one at a step older than its latest, or (not on pile states, where a
        new episode id is how a restarted simulator looks) at an episode it will not reach."""
        real = list(self.bus.latest_key)
        if real and self.rng.random() < 0.5:
            worker = self.rng.choice(real)
            if channel not in ("DEEPBIN_PILE_STATE", "DEEPBIN_SIM_INFO") and self.rng.random() < 0.3:
                latest_episode = self.bus.latest_key[worker][0]
                episode = self.rng.choice([latest_episode + 1000, 10**12, INT64[1]])
                return worker, episode, self.rng.choice([0, 1, self.rng.randrange(0, 100), INT32[1]])
            episode, step = self.bus.stale_key(worker)
            return worker, episode, step
        worker = self.rng.choice([self.rng.randrange(1000, 100000), -1, INT32[0], INT32[1], self.rng.randrange(7, 64)])
        worker = worker if worker not in real else INT32[1]
        episode = self.rng.choice([0, 1, self.rng.randrange(0, 100), 10**12, INT64[1], -1, INT64[0]])
        step = self.rng.choice([0, 1, self.rng.randrange(0, 100), INT32[1], -1, INT32[0]])
        return worker, episode, step

    # Half the crafted messages are plain: plausible content (valid ids, unit quaternions, values
    # in range) behind their non-live header, so that they pass validation and reach what each
    # consumer does with a header (a key of another step, another worker); the others extreme.
    plain = False

    def utime(self) -> int:
        if self.plain:
            return now_us()
        return self.rng.choice([now_us(), 0, -1, INT64[1], INT64[0], now_us() - 10**12])

    def value(self, normal: float, finite_only: bool = False) -> float:
        if self.plain:
            return normal
        r = self.rng.random()
        if r < 0.3:
            return normal
        if r < 0.9 or finite_only:
            return self.rng.choice(EXTREME_DOUBLES)
        return self.rng.choice(NON_FINITE)

    def position(self, normal: float) -> float:
        """An item coordinate: extreme ones only with the extreme states (those the planner hands
        FCL: positions far outside any crate, 1e250 m among them); without, within +-1 m or not
        finite (which validation rejects)."""
        if self.extreme_state or self.plain:
            return self.value(normal)
        return self.rng.choice([normal, normal, self.rng.uniform(-1.0, 1.0), self.rng.choice(NON_FINITE)])

    def catalog_hash(self) -> int:
        real = self.bus.catalog_hash
        if real is not None and self.rng.random() < 0.8:
            return real
        return self.rng.choice([0, -1, INT64[1], self.rng.randrange(*INT64)])

    def item_id(self) -> int:
        if self.plain:
            return self.rng.randrange(0, 10)
        return self.rng.choice([self.rng.randrange(0, 10), self.rng.randrange(0, 200), -1, 10**6, INT32[1], INT32[0]])

    def quaternion(self) -> list[float]:
        r = self.rng.random()
        if r < 0.4 or self.plain:
            q = [self.rng.gauss(0, 1) for _ in range(4)]
            n = math.sqrt(sum(x * x for x in q)) or 1.0
            return [x / n for x in q]
        if r < 0.7:
            return [0.0, 0.0, 0.0, 0.0]
        return [self.value(1.0) for _ in range(4)]

    # --- crafted messages ---------------------------------------------------------------------
    def pile_state(self) -> pile_state_t:
        m = pile_state_t()
        m.worker_id, m.episode_id, m.step_index = self.header("DEEPBIN_PILE_STATE")
        m.utime, m.catalog_hash = self.utime(), self.catalog_hash()
        n = self.rng.choice([0, 1, 2, 10, 64])
        same_spot = self.rng.random() < 0.2  # every item at one point: all overlapping
        for i in range(n):
            item = item_pose_t()
            item.item_id = i if self.rng.random() < 0.5 else self.item_id()
            item.position_m = [0.0, 0.0, 0.05] if same_spot else [self.position(0.01 * i), self.position(0.0),
                                                                   self.position(0.05)]
            item.orientation_wxyz = self.quaternion()
            m.items.append(item)
        m.num_items = n
        return m

    def extreme_pile_state(self) -> pile_state_t:
        """The issue's state: the running catalog's hash, two valid items with unit quaternions,
        one at x = 1e250 m (finite, so it passes a check for finite numbers)."""
        m = pile_state_t()
        real = list(self.bus.latest_key)
        if self.extreme_sent == 0 or not real or self.rng.random() < 0.5:
            # A valid worker id no simulator has (the planner answers every worker), episode 0 step 0.
            m.worker_id = next(w for w in range(7, 1000) if w not in real)
        else:
            m.worker_id = self.rng.choice(real)
            m.episode_id, m.step_index = self.bus.stale_key(m.worker_id)
        m.utime, m.catalog_hash = now_us(), self.bus.catalog_hash
        for item_id, x in ((0, 1e250), (1, 0.0)):
            item = item_pose_t()
            item.item_id, item.position_m, item.orientation_wxyz = item_id, [x, 0.0, 0.03], [1.0, 0.0, 0.0, 0.0]
            m.items.append(item)
        m.num_items = 2
        return m

    def candidate(self) -> grasp_candidate_t:
        c = grasp_candidate_t()
        c.kind = 0 if self.plain else self.rng.choice([0, 1, -1, 2, 127, -128])
        c.item_id = self.item_id()
        c.grasp_index = self.rng.randrange(0, 5) if self.plain else self.rng.choice([-1, 0, 5, INT32[1], INT32[0]])
        c.x_m, c.y_m, c.theta_rad, c.depth_m = (self.value(0.0), self.value(0.0), self.value(0.5), self.value(0.05))
        c.p_grasp = self.value(0.5)
        c.orientation = self.quaternion()
        c.opening_m = self.value(0.03)
        c.push_direction = [self.value(0.0), self.value(0.0), self.value(0.0)]  # (a grasp's: 0 0 0)
        c.push_length_m = self.value(0.0)
        return c

    def candidates(self) -> grasp_candidates_t:
        m = grasp_candidates_t()
        m.worker_id, m.episode_id, m.step_index = self.header("DEEPBIN_CANDIDATES")
        m.utime = self.utime()
        m.candidates = [self.candidate() for _ in range(self.rng.choice([0, 1, 3, 64]))]
        m.num_candidates = len(m.candidates)
        return m

    def action(self) -> grasp_action_t:
        m = grasp_action_t()
        m.worker_id, m.episode_id, m.step_index = self.header("DEEPBIN_ACTION")
        m.utime = self.utime()
        m.kind = 0 if self.plain else self.rng.choice([0, 1, 2, 3, -1, 4, 127, -128])
        m.grasp = self.candidate()
        return m

    def step_result(self) -> step_result_t:
        m = step_result_t()
        m.worker_id, m.episode_id, m.step_index = self.header("DEEPBIN_STEP_RESULT")
        m.utime = self.utime()
        m.action_kind = 0 if self.plain else self.rng.choice([0, 1, 2, 3, -1, 127])
        m.target_item_id = self.item_id()
        m.grasp_succeeded = self.rng.random() < 0.5
        m.reward = self.value(1.0)
        m.removed_ids = [self.item_id() for _ in range(self.rng.choice([0, 1, 64]))]
        m.num_removed = len(m.removed_ids)
        m.fell_out_ids = [self.item_id() for _ in range(self.rng.choice([0, 2]))]
        m.num_fell_out = len(m.fell_out_ids)
        m.episode_done = self.rng.random() < 0.5
        m.termination = 0 if self.plain else self.rng.choice([0, 1, 2, 3, 4, 5, 6, -1, 127])
        m.settle_sim_s, m.max_penetration_m, m.step_wall_s = self.value(0.5), self.value(0.001), self.value(0.1)
        m.settle_cap_hit = self.rng.random() < 0.5
        return m

    def sim_info(self) -> sim_info_t:
        m = sim_info_t()
        m.worker_id, m.episode_id, m.step_index = self.header("DEEPBIN_SIM_INFO")
        m.utime = self.utime()
        m.base_seed, m.pile_seed = self.rng.randrange(*INT64), self.rng.randrange(*INT64)
        m.items_per_episode = 10 if self.plain else self.rng.choice([10, 0, -1, 65, INT32[1], INT32[0]])
        m.catalog_hash = self.catalog_hash()
        m.catalog_dir = self.rng.choice(["", "/nonexistent/catalog", "../../../../etc", "x" * 4000, "\u00e9\u0000z",
                                         "/proc/self/mem"])
        return m

    def lying_count(self, channel: str, data: bytes) -> bytes:
        """`data` with its first count replaced by a negative, huge or off-by-one number."""
        offset = COUNT_OFFSETS[channel]
        count = struct.unpack_from(">i", data, offset)[0]
        lie = self.rng.choice([-1, INT32[0], INT32[1], 65, 10**6, count + 1, count - 1 if count > 0 else -5])
        return data[:offset] + struct.pack(">i", lie) + data[offset + 4:]

    # --- junk ---------------------------------------------------------------------------------
    def flipped(self, data: bytes) -> bytes:
        b = bytearray(data)
        for _ in range(self.rng.choice([1, 1, 2, 4, 16])):
            if b:
                b[self.rng.randrange(len(b))] ^= self.rng.randrange(1, 256)
        return bytes(b)

    def random_bytes(self, channel: str) -> bytes:
        r = self.rng.random()
        length = self.rng.randrange(0, 600)
        body = bytes(self.rng.getrandbits(8) for _ in range(length))
        if r < 0.4:  # behind the channel's fingerprint: past the first check of the decoder
            return CHANNELS[channel]._get_packed_fingerprint() + body
        return body

    def withhold(self, channel: str, data: bytes) -> bool:
        """Whether `data` must not be sent: in exact mode when it decodes (as a C++ consumer
        would see it) with a live header (a real-looking forgery is beyond any check); without
        the extreme states when it is a pile state with a finite coordinate beyond 1 m (a
        flipped exponent byte makes one)."""
        try:
            m = CHANNELS[channel].decode(data)
        except Exception:
            return False
        if not self.extreme_state and isinstance(m, pile_state_t) and any(
                math.isfinite(c) and abs(c) > 1.0 for item in m.items for c in item.position_m):
            return True
        return self.mode == "exact" and self.bus.live(channel, m.worker_id, (m.episode_id, m.step_index))

    # --- sending ------------------------------------------------------------------------------
    def publish(self, channel: str, data: bytes, kind: str) -> None:
        self.bus.mark_ours(data)
        self.bus.lc.publish(channel, data)
        self.sent[kind] += 1
        self.per_channel[channel] += 1

    # Shares of what is sent: crafted, exact copies, mangled copies (the rest: random bytes).
    SHARES = {"exact": (0.35, 0.25, 0.25), "junk": (0.0, 0.1, 0.6)}

    def one(self) -> None:
        channel = self.rng.choice(list(CHANNELS))
        recent = self.bus.recent[channel]
        crafted, copies, mangled = self.SHARES[self.mode]
        r = self.rng.random()
        if r < crafted:
            craft = {"DEEPBIN_PILE_STATE": self.pile_state, "DEEPBIN_CANDIDATES": self.candidates,
                     "DEEPBIN_ACTION": self.action, "DEEPBIN_STEP_RESULT": self.step_result,
                     "DEEPBIN_SIM_INFO": self.sim_info}[channel]
            self.plain = self.rng.random() < 0.5
            data = craft().encode()
            self.plain = False
            if channel in COUNT_OFFSETS and self.rng.random() < 0.2:
                data, kind = self.lying_count(channel, data), "crafted_lying_count"
            else:
                kind = "crafted"
            if not self.withhold(channel, data):
                self.publish(channel, data, kind)
        elif r < crafted + copies and recent:
            # An exact copy: the latest (duplicated) or an older one (reordered).
            data = recent[-1] if self.rng.random() < 0.5 else self.rng.choice(recent)
            self.publish(channel, data, "duplicate" if data is recent[-1] else "reordered")
        elif r < crafted + copies + mangled and recent:
            data = self.rng.choice(recent)
            r2 = self.rng.random()
            if r2 < 0.7:
                data, kind = self.flipped(data), "flipped"
            elif r2 < 0.85:
                data, kind = data[:self.rng.randrange(len(data))], "truncated"
            else:
                data, kind = data + bytes(self.rng.getrandbits(8) for _ in range(self.rng.randrange(1, 64))), "extended"
            if self.withhold(channel, data):
                self.withheld += 1
            else:
                self.publish(channel, data, kind)
        else:
            self.publish(channel, self.random_bytes(channel), "random_bytes")

    def run(self, seconds: float | None, ready_file: str | None) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: setattr(self, "_stop", True))
        if ready_file:  # subscribed: from now on nothing on the bus is missed
            Path(ready_file).write_text(f"{os.getpid()}\n")
        started = time.monotonic()
        next_extreme = started
        period = 1.0 / self.rate
        next_send = started
        while not self._stop and (seconds is None or time.monotonic() - started < seconds):
            self.bus.pump(max(0.0, min(0.05, next_send - time.monotonic())))
            now = time.monotonic()
            if self.extreme_state and self.bus.catalog_hash is not None and now >= next_extreme:
                self.publish("DEEPBIN_PILE_STATE", self.extreme_pile_state().encode(), "extreme_state")
                self.extreme_sent += 1
                next_extreme = now + 2.0
            burst = 0
            while next_send <= time.monotonic() and burst < 50:
                self.one()
                next_send += period
                burst += 1
            if time.monotonic() - next_send > 1.0:  # behind (a loaded machine): no endless catch-up
                next_send = time.monotonic()

    def stats(self, seconds: float) -> dict:
        return {"mode": self.mode, "seconds": seconds, "rate_target": self.rate, "sent": dict(self.sent),
                "sent_total": sum(self.sent.values()), "per_channel": dict(self.per_channel),
                "withheld_live_headers": self.withheld, "extreme_states": self.extreme_sent,
                "real_received": dict(self.bus.real_received),
                "real_workers": sorted(self.bus.latest_key), "catalog_hash_seen": self.bus.catalog_hash is not None}


def cmd_publish(args) -> int:
    publisher = Publisher(args.lcm_url, args.mode, args.rate, not args.no_extreme_state, args.seed)
    started = time.monotonic()
    publisher.run(args.seconds, args.ready_file)
    stats = publisher.stats(time.monotonic() - started)
    text = json.dumps(stats, indent=2)
    if args.stats:
        Path(args.stats).write_text(text + "\n")
    print(text, flush=True)
    return 0


def isolated_url(offset: int) -> str:
    """A ttl=0 multicast URL of this process's own (as tests/apps/process_harness.hpp picks them)."""
    return f"udpm://239.255.76.67:{20000 + (os.getpid() * 8 + offset) % 40000}?ttl=0"


def stop_process(process: subprocess.Popen, timeout: float = 30.0) -> int:
    """SIGTERM (the launcher then stops its children), SIGKILL only if it does not end."""
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


def hostile_eval(build: Path, out: Path, url: str, policy: str, episodes: int, seed: int, mode: str, rate: float,
                 extreme_state: bool, timeout: float, extra=(), workers: int = 1) -> dict:
    """One `deepbin eval` on `url` under a publisher (rate 0: none). Returns its exit code,
    stderr, the publisher's stats and the episodes written."""
    out.mkdir(parents=True, exist_ok=True)
    publisher = None
    if rate > 0:
        ready = out / "publisher.ready"
        ready.unlink(missing_ok=True)
        argv = [sys.executable, __file__, "publish", "--lcm-url", url, "--mode", mode, "--rate", str(rate),
                "--seed", str(seed), "--stats", str(out / "publisher.json"), "--ready-file", str(ready)]
        if not extreme_state:
            argv.append("--no-extreme-state")
        publisher = subprocess.Popen(argv, stdout=subprocess.DEVNULL)
        deadline = time.monotonic() + 30
        while not ready.exists() and publisher.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    eval_dir = out / "eval"
    with open(out / "eval.stderr", "w") as err:
        process = subprocess.Popen([str(build / "apps" / "deepbin"), "eval", "--policy", policy, "--episodes",
                                    str(episodes), "--seed", str(seed), "--workers", str(workers), "--lcm-url", url, "--out",
                                    str(eval_dir), *extra], stdout=subprocess.DEVNULL, stderr=err)
        try:
            code = process.wait(timeout)
        except subprocess.TimeoutExpired:
            stop_process(process)
            code = None  # timed out
    stats = {}
    if publisher is not None:
        stop_process(publisher)
        if (out / "publisher.json").exists():
            stats = json.loads((out / "publisher.json").read_text())
    rows = []
    if (eval_dir / "episodes.csv").exists():
        rows = (eval_dir / "episodes.csv").read_text().splitlines()[1:]
    return {"code": code, "stderr": (out / "eval.stderr").read_text(), "publisher": stats, "episodes": len(rows),
            "dir": eval_dir}


def cmd_evals(args) -> int:
    build = Path(args.build).resolve()
    out = Path(args.out)
    results = []
    for i in range(args.evals):
        url = isolated_url(i % 8)
        started = time.monotonic()
        r = hostile_eval(build, out / f"eval{i:02d}", url, args.policy, args.episodes, args.seed + i, args.mode,
                         args.rate, args.extreme_state, args.timeout, workers=args.workers)
        ok = r["code"] == 0 and r["episodes"] == args.episodes
        results.append(ok)
        crashed = [line for line in r["stderr"].splitlines() if "killed by signal" in line or "should have been" in line]
        print(f"eval {i + 1}/{args.evals}: exit {r['code']}, {r['episodes']}/{args.episodes} episodes, "
              f"{r['publisher'].get('sent_total', 0)} hostile messages, {time.monotonic() - started:.0f} s"
              f"{'' if ok else ' FAILED'}{(': ' + crashed[0]) if crashed else ''}", flush=True)
    print(f"{sum(results)} of {args.evals} evaluations finished with {args.episodes} episodes")
    return 0 if all(results) else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("publish", help="publish hostile traffic on a URL until stopped")
    p.add_argument("--lcm-url", required=True)
    p.add_argument("--mode", choices=["exact", "junk"], default="exact")
    p.add_argument("--rate", type=float, default=300.0, help="messages per second (all channels)")
    p.add_argument("--seconds", type=float, default=None)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--no-extreme-state", action="store_true",
                   help="leave out the issue's x = 1e250 pile state and item positions beyond +-1 m")
    p.add_argument("--stats", default=None, help="write what was sent here (JSON)")
    p.add_argument("--ready-file", default=None, help="written once subscribed")
    e = sub.add_parser("evals", help="evaluations under junk traffic, each must finish all its episodes")
    e.add_argument("--evals", type=int, default=10)
    e.add_argument("--episodes", type=int, default=20)
    e.add_argument("--policy", default="greedy_highest")
    e.add_argument("--seed", type=int, default=1)
    e.add_argument("--workers", type=int, default=1, help="simulator + planner pairs per evaluation")
    e.add_argument("--mode", choices=["exact", "junk"], default="junk")
    e.add_argument("--rate", type=float, default=300.0)
    e.add_argument("--extreme-state", action="store_true",
                   help="also the issue's x = 1e250 pile state every 2 s and crafted items beyond +-1 m")
    e.add_argument("--timeout", type=float, default=900.0, help="per evaluation [s]")
    e.add_argument("--out", default="hostile_evals")
    e.add_argument("--build", default=os.environ.get("DEEPBIN_BUILD_DIR", str(Path(__file__).resolve().parents[2] / "build")))
    args = parser.parse_args(argv)
    if args.command == "publish":
        lcm_ttl_check(args.lcm_url)
        return cmd_publish(args)
    return cmd_evals(args)


def lcm_ttl_check(url: str) -> None:
    """Traffic stays on this host (ttl=0), as the deepbin programs insist without --allow-off-host."""
    options = url.split("?", 1)[1].split("&") if "?" in url else []
    ttl = [o for o in options if o.startswith("ttl=")]
    if not url.startswith("udpm://") or ttl not in ([], ["ttl=0"]):
        sys.exit(f"hostile_traffic.py: '{url}' must be udpm with ttl=0 (traffic stays on this host)")


if __name__ == "__main__":
    sys.exit(main())
