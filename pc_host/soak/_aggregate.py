"""The soak's account of its ticks, kept in a fixed footprint whatever the duration.

``SoakAggregate`` is a run-log sink (``telemetry(rows)``, ``dynamics(rows)``: the PC host's
drains feed it, in tick order) plus ``begin_repetition`` / ``end_repetition`` around each
repetition and ``poll(now_ns)`` between them. It keeps:

- histograms (shared.latency's recorder rows, HdrHistogram's layout) of the tick lateness
  (raw, and corrected for coordinated omission: pc_host.soak._hist), the DSP's compute, the
  model age and the PC's model compute, for the whole soak and per interval (each interval's
  written to the HdrHistogram logs ``intervals`` hands it, then reset);
- per-interval maxima and minima (``IntervalSeries``: pairs merge when full) with the
  resources sampled at each interval's end (``sample()``: the DSP's and the PC's RSS, open
  descriptors, CPU time);
- every stall (a wake-up >= ``stall_ns`` late) as an event, up to ``max_events`` (then only
  counted): when, how long, the deadlines it missed, the state, the repetition, and what it
  cost in tracking error (the worst error in the ``cost_s`` after it minus the worst in the
  ``cost_s`` before it);
- the ``worst`` stalls' rows with ``context`` rows either side (the decimated log);
- per repetition: the tracking error from the plant's truth over its track phase (leg
  length true_l - l_d: RMS over the ticks and legs, and max; the encoders' e_m beside it).

Pure of clocks: time comes with the rows (``feedback.t_ns``) and with ``poll``; ``sample``
is injected. The tracking error per tick is leg-space (no forward kinematics per tick on
the PC's thread).
"""

from __future__ import annotations

import numpy as np

from pc_host.soak._hist import as_int64, empty_row
from pc_host.soak._series import IntervalSeries, empty_interval
from shared.host_steal import HOST_GAP_NS
from shared.latency import COUNTS, MAX, MIN, TOTAL, record_lateness_into, record_values_into
from shared.records import TELEMETRY
from shared.servo_states import ServoState, pc_model_rows

STALL_NS = 1_000_000
EVENT = np.dtype([("row", np.int64), ("tick", np.int64), ("t_s", np.float64),
                  ("lateness_ns", np.int64), ("missed", np.int64), ("state", np.int32),
                  ("repetition", np.int32), ("error_before_m", np.float64),
                  ("error_after_m", np.float64), ("host_paused_ns", np.int64)])
HISTOGRAMS = ("lateness_ns", "lateness_raw_ns", "exec_ns", "model_age_ticks", "pc_compute_ns")
_RUNNING = int(ServoState.RUNNING)


def merge_row(into: np.ndarray, row: np.ndarray) -> None:
    """Add recorder row ``row`` into ``into`` (counts and totals add, min and max kept)."""
    into[COUNTS:] += row[COUNTS:]
    into[TOTAL] += row[TOTAL]
    into[MIN] = min(into[MIN], row[MIN])
    into[MAX] = max(into[MAX], row[MAX])


def tick_error_m(rows: np.ndarray) -> np.ndarray:
    """Per row the worst leg's tracking error, m: |true_l - l_d| where the plant's truth is
    known, else the encoders' |e_m| (n,)."""
    true = np.abs(rows["true_l_m"] - rows["setpoint"]["l_d_m"]).max(axis=1)
    enc = np.abs(rows["feedback"]["e_m"]).max(axis=1)
    return np.where(rows["truth_valid"] == 1, true, enc)


class SoakAggregate:
    """See the module docstring. ``period_ns``: the servo period; ``interval_s``: the base
    interval of the series and of the interval logs; ``t0_ns``: the soak's start on the
    rows' clock; ``sample()``: a dict of the resources (``dsp_rss_b``, ``pc_rss_b``,
    ``dsp_fds``, ``pc_fds``, ``dsp_cpu_s``, ``pc_cpu_s``) or None; ``intervals``: {name:
    IntervalLog} for some of HISTOGRAMS; ``worst``/``context``: stalls kept with rows."""

    def __init__(self, period_ns: int, interval_s: float, t0_ns: int, *, sample=None,
                 intervals=None, worst: int = 16, context: int = 100, cost_s: float = 0.2,
                 stall_ns: int = STALL_NS, max_events: int = 10_000,
                 series_capacity: int = 1024, ring_rows: int = 4096):
        self.period_ns, self.t0_ns = int(period_ns), int(t0_ns)
        self.interval_ns = int(interval_s * 1e9)
        self.sample, self.intervals = sample, dict(intervals or {})
        self.stall_ns = int(stall_ns)
        self.cost_rows = max(1, int(cost_s * 1e9) // self.period_ns)
        self.context = int(context)
        if ring_rows < 2 * max(self.context, self.cost_rows) + 1024 + 1:
            raise ValueError(f"ring_rows: found {ring_rows}, expected at least "
                             f"{2 * max(self.context, self.cost_rows) + 1025} (the context "
                             "and cost windows either side of a drain of 1024 rows)")
        self.total = {name: empty_row() for name in HISTOGRAMS}
        self._interval = {name: empty_row() for name in HISTOGRAMS}
        self.series = IntervalSeries(series_capacity)
        self._row = empty_interval()
        self._interval_end_ns = self.t0_ns + self.interval_ns
        self._interval_start_ns = self.t0_ns
        # The last ring_rows rows, by their sequence number (rows seen so far) mod ring_rows.
        self._ring = np.zeros(ring_rows, TELEMETRY)
        self._ring_err = np.zeros(ring_rows)
        self.rows_seen = 0
        self.events = np.zeros(max_events, EVENT)
        self.n_events = 0
        self.events_dropped = 0
        self._pending: list[int] = []           # event indices waiting for their "after"
        self.worst = np.zeros((worst, 2 * self.context + 1), TELEMETRY)
        self.worst_event = np.full(worst, -1, np.int64)     # event index in each slot
        self.overruns = 0
        self.stalls = 0
        self.ticks = 0
        # Wake-ups shared.host_steal.HOST_GAP_NS late or more (the host's, on the VMs: the
        # floor's are counted by the same rule), the deadlines they skipped, and how many
        # of them the DSP measured steal in (host_paused_ns in its row or the row before:
        # a steal inside a tick, between its read and its write, is that tick's, and the
        # next tick's wake-up is the late one).
        self.host_gaps = 0
        self.host_missed = 0
        self.host_gaps_stolen = 0
        self._last_paused_ns = 0
        # Each repetition's record goes to the caller (the runner spills it to disk): only
        # these tallies stay, a fixed footprint for any number of repetitions.
        self.repetitions_ended = 0
        self.repetitions_held = 0           # ended with a non-zero exit code
        self.repetition_lateness_max_ns = 0
        self._rep = None
        self._last_overruns: int | None = None
        self.closed_intervals = 0
        self.fifo_min = -1
        self.last_tick = -1

    # ---- repetitions -----------------------------------------------------------------------
    def begin_repetition(self, index: int, phases: dict) -> None:
        """A repetition starts; ``phases`` is its PC's RunReport.phases (filled before RUN:
        read at each batch)."""
        self._finish_pending(force=True)
        self._rep = {"index": index, "phases": phases, "sq": 0.0, "n": 0, "max": 0.0,
                     "enc_sq": 0.0, "enc_max": 0.0, "ticks": 0, "overruns": 0, "stalls": 0,
                     "lateness_max_ns": 0}
        self._last_overruns = None

    def end_repetition(self, outcome: dict) -> dict:
        """The repetition's figures with the caller's ``outcome`` facts merged in (not kept:
        the caller keeps the record)."""
        self._finish_pending(force=True)
        r, self._rep = self._rep, None
        n = r["n"]
        out = {"index": r["index"], "ticks": r["ticks"], "track_ticks": n // 6,
               "tracking_rms_m": float(np.sqrt(r["sq"] / n)) if n else None,
               "tracking_max_m": r["max"] if n else None,
               "tracking_enc_rms_m": float(np.sqrt(r["enc_sq"] / n)) if n else None,
               "tracking_enc_max_m": r["enc_max"] if n else None,
               "overruns": r["overruns"], "stalls": r["stalls"],
               "lateness_max_ns": r["lateness_max_ns"], **outcome}
        self.repetitions_ended += 1
        self.repetitions_held += 1 if out.get("exit_code") else 0
        self.repetition_lateness_max_ns = max(self.repetition_lateness_max_ns,
                                              int(r["lateness_max_ns"]))
        return out

    def sample_at_rest(self, now_ns: int) -> dict:
        """The resources (``sample()``) between two repetitions, when neither process holds
        a repetition's buffers: ``{"t_s", dsp_rss_b, pc_rss_b, ...}`` ({} without a
        sampler). The growth verdicts read these: samples at one phase, not at any."""
        if self.sample is None:
            return {}
        return {"t_s": (now_ns - self.t0_ns) * 1e-9, **(self.sample() or {})}

    # ---- the sink --------------------------------------------------------------------------
    def telemetry(self, rows: np.ndarray) -> None:
        ticks = rows["feedback"]["tick"]
        if len(rows) and ticks[0] <= self.last_tick:
            # A new PC's drain starts at the ring's oldest row: rows the last one read come
            # again. Each tick counts once.
            rows = rows[ticks > self.last_tick]
        if not len(rows):
            return
        self.last_tick = int(rows["feedback"]["tick"][-1])
        t_ns = rows["feedback"]["t_ns"]
        # A batch that crosses an interval's end: split it there (rows in time order).
        while len(rows) and t_ns[-1] >= self._interval_end_ns:
            k = int(np.searchsorted(t_ns, self._interval_end_ns))
            self._record(rows[:k])
            self._close_interval()
            rows, t_ns = rows[k:], t_ns[k:]
        self._record(rows)

    def dynamics(self, rows: np.ndarray) -> None:
        rows = rows.reshape(-1)
        ns = as_int64(rows["compute_ns"])
        record_values_into(self._interval["pc_compute_ns"], ns)
        if len(ns):
            self._row["pc_compute_max_ns"] = max(int(self._row["pc_compute_max_ns"]),
                                                 int(ns.max()))

    def poll(self, now_ns: int) -> None:
        """Close the intervals that ended by ``now_ns`` (between repetitions: no rows)."""
        while now_ns >= self._interval_end_ns:
            self._close_interval()

    def close(self, now_ns: int) -> None:
        """The soak's end: the last (partial) interval closed, pending events finished."""
        self._finish_pending(force=True)
        if now_ns > self._interval_start_ns:
            self._interval_end_ns = now_ns
            self._close_interval()

    # ---- inside ----------------------------------------------------------------------------
    def _record(self, rows: np.ndarray) -> None:
        n = len(rows)
        if not n:
            return
        st, fb = rows["status"], rows["feedback"]
        late = as_int64(st["lateness_ns"])
        iv, row = self._interval, self._row
        record_lateness_into(iv["lateness_ns"], late, self.period_ns)
        record_values_into(iv["lateness_raw_ns"], late)
        record_values_into(iv["exec_ns"], as_int64(st["exec_ns"]))
        model = pc_model_rows(rows)
        ages = as_int64(st["model_age_ticks"][model])
        record_values_into(iv["model_age_ticks"], ages)
        running = fb["state"] == _RUNNING
        overruns = np.asarray(st["overruns"])
        prev = self._last_overruns if self._last_overruns is not None else int(overruns[0])
        missed = int(overruns[-1]) - prev
        self._last_overruns = int(overruns[-1])
        stall = late >= self.stall_ns
        err = tick_error_m(rows)
        row["ticks"] += n
        row["lateness_max_ns"] = max(int(row["lateness_max_ns"]), int(late.max()))
        row["exec_max_ns"] = max(int(row["exec_max_ns"]), int(st["exec_ns"].max()))
        if len(ages):
            row["model_age_max_ticks"] = max(int(row["model_age_max_ticks"]), int(ages.max()))
        if running.any():
            fmin = int(st["fifo_level"][running].min())
            row["fifo_min"] = fmin if row["fifo_min"] < 0 else min(int(row["fifo_min"]), fmin)
            self.fifo_min = fmin if self.fifo_min < 0 else min(self.fifo_min, fmin)
        row["overruns"] += missed
        row["stalls"] += int(stall.sum())
        row["error_sq_sum_m2"] += float((err[running] ** 2).sum())
        row["error_n"] += int(running.sum())
        if running.any():
            row["error_max_m"] = max(float(row["error_max_m"]), float(err[running].max()))
        self.ticks += n
        self.overruns += missed
        self.stalls += int(stall.sum())
        host = late >= HOST_GAP_NS
        paused = np.asarray(st["host_paused_ns"])
        if host.any():
            before = np.concatenate(([self._last_paused_ns], paused[:-1]))
            self.host_gaps += int(host.sum())
            self.host_missed += int((late[host] // self.period_ns).sum())
            self.host_gaps_stolen += int(((paused > 0) | (before > 0))[host].sum())
        self._last_paused_ns = int(paused[-1])
        self._track(rows, running)
        seq0 = self.rows_seen
        cap = len(self._ring)
        at = (seq0 + np.arange(n)) % cap
        self._ring[at] = rows
        self._ring_err[at] = np.where(running, err, np.nan)   # cost: tracking ticks only
        self.rows_seen += n
        for k in np.flatnonzero(stall):
            self._event(seq0 + int(k), rows[k], int(late[k]))
        self._finish_pending(force=False)

    def _track(self, rows: np.ndarray, running: np.ndarray) -> None:
        r = self._rep
        if r is None:
            return
        n = len(rows)
        r["ticks"] += n
        late = rows["status"]["lateness_ns"]
        r["lateness_max_ns"] = max(r["lateness_max_ns"], int(late.max()))
        r["stalls"] += int((late >= self.stall_ns).sum())
        ov = rows["status"]["overruns"]
        r["overruns"] = int(ov[-1]) - int(r.setdefault("overruns0", int(ov[0])))
        span = r["phases"].get("track")
        if not span:
            return
        sp_tick = rows["setpoint"]["tick"]
        inside = running & (sp_tick >= span[0]) & (sp_tick <= span[1])
        truth = inside & (rows["truth_valid"] == 1)
        if truth.any():
            e = (rows["true_l_m"] - rows["setpoint"]["l_d_m"])[truth]
            r["sq"] += float((e * e).sum())
            r["n"] += e.size
            r["max"] = max(r["max"], float(np.abs(e).max()))
            enc = rows["feedback"]["e_m"][truth]
            r["enc_sq"] += float((enc * enc).sum())
            r["enc_max"] = max(r["enc_max"], float(np.abs(enc).max()))

    def _event(self, seq: int, row: np.ndarray, late: int) -> None:
        if self.n_events == len(self.events):
            self.events_dropped += 1
            return
        e = self.events[self.n_events]
        e["row"], e["tick"] = seq, int(row["feedback"]["tick"])
        e["t_s"] = (int(row["feedback"]["t_ns"]) - self.t0_ns) * 1e-9
        e["lateness_ns"], e["missed"] = late, late // self.period_ns
        e["state"] = int(row["feedback"]["state"])
        e["host_paused_ns"] = int(row["status"]["host_paused_ns"])
        e["repetition"] = -1 if self._rep is None else self._rep["index"]
        self._pending.append(self.n_events)
        self.n_events += 1

    def _window_max(self, a: int, b: int) -> float:
        """Max of the ring's tracking error over sequence numbers a .. b - 1 still held
        (NaN: none, or none of them tracking)."""
        a = max(a, self.rows_seen - len(self._ring), 0)
        b = min(b, self.rows_seen)
        window = self._ring_err[np.arange(a, b) % len(self._ring)] if b > a else []
        finite = window[np.isfinite(window)] if len(window) else window
        return float(finite.max()) if len(finite) else float("nan")

    def _finish_pending(self, force: bool) -> None:
        """Events whose "after" window is in (or, ``force``: whatever is), costed; the
        worst kept with their rows."""
        keep = []
        for i in self._pending:
            e = self.events[i]
            seq = int(e["row"])
            if not force and self.rows_seen < seq + 1 + max(self.cost_rows, self.context):
                keep.append(i)
                continue
            e["error_before_m"] = self._window_max(seq - self.cost_rows, seq)
            e["error_after_m"] = self._window_max(seq + 1, seq + 1 + self.cost_rows)
            self._keep_worst(i, seq)
        self._pending = keep

    def _keep_worst(self, i: int, seq: int) -> None:
        slots = self.worst_event
        if not len(slots):
            return
        late = [self.events[j]["lateness_ns"] if j >= 0 else -1 for j in slots]
        k = int(np.argmin(late))
        if late[k] >= self.events[i]["lateness_ns"]:
            return
        c = self.context
        idx = np.arange(seq - c, seq + c + 1)
        held = (idx >= max(0, self.rows_seen - len(self._ring))) & (idx < self.rows_seen)
        self.worst[k] = np.zeros((), TELEMETRY)
        self.worst[k][held] = self._ring[idx[held] % len(self._ring)]
        slots[k] = i

    def _close_interval(self) -> None:
        row, iv = self._row, self._interval
        row["start_s"] = (self._interval_start_ns - self.t0_ns) * 1e-9
        row["end_s"] = (self._interval_end_ns - self.t0_ns) * 1e-9
        if self.sample is not None:
            s = self.sample()
            for key, value in (s or {}).items():
                row[key] = value
        self.series.append(row)
        for name, log in self.intervals.items():
            log.write(iv[name], float(row["start_s"]), float(row["end_s"]))
        for name in HISTOGRAMS:
            merge_row(self.total[name], iv[name])
            iv[name][:] = empty_row()
        self._row = empty_interval()
        self._interval_start_ns = self._interval_end_ns
        self._interval_end_ns += self.interval_ns
        self.closed_intervals += 1

    def stall_events(self) -> np.ndarray:
        return self.events[:self.n_events]

    def worst_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """(event indices (k,), their rows (k, 2 context + 1)) of the worst stalls kept,
        worst first."""
        used = np.flatnonzero(self.worst_event >= 0)
        order = used[np.argsort(-self.events["lateness_ns"][self.worst_event[used]])]
        return self.worst_event[order], self.worst[order]


