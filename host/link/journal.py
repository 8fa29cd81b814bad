"""The job journal: every line's state in SQLite (WAL), so an interrupted job can be resumed.

States: pending → sent → acked → done. "sent" is committed *before* the bytes go out, so
after a crash a line is never believed unsent when the controller may have it; which of
the sent lines actually ran is settled at resume time from the controller's position
(host.link.resume). "done" is known either when the controller goes Idle, or from the
planner count: of the acknowledged lines, at most (planner blocks in use) motion lines can
still be waiting, so every acknowledged line before those is complete.
"""
import hashlib
import json
import re
import sqlite3
import time
from pathlib import Path

from host.errors import InputError

PENDING, SENT, ACKED, DONE = 0, 1, 2, 3
STATE_NAMES = {PENDING: "pending", SENT: "sent", ACKED: "acked", DONE: "done"}
_MOTION = re.compile(r"[XYZ][-+.\d]|G0?[0-3](?!\d)|G28|G30|G38")

SCHEMA = """
CREATE TABLE IF NOT EXISTS job (k TEXT PRIMARY KEY, v TEXT);
CREATE TABLE IF NOT EXISTS line (idx INTEGER PRIMARY KEY, src INTEGER, text TEXT, motion INTEGER, state INTEGER);
CREATE TABLE IF NOT EXISTS event (t REAL, kind TEXT, detail TEXT);
"""


def file_digest(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def journal_path_for(job_path):
    return Path(str(job_path) + ".journal.sqlite")


def check_replaceable(path):
    """A new journal may be written at `path`: nothing is there, or an earlier journal."""
    path = Path(path)
    if path.exists() and not is_journal(path):
        raise InputError(path, None, "exists and is not a kerf job journal: not overwritten")
    if not path.parent.is_dir():
        raise InputError(path, None, f"no such folder {path.parent}")


def is_journal(path):
    """Whether `path` is a journal that Journal.create wrote (SQLite with the job's digest)."""
    try:
        with open(path, "rb") as f:
            if f.read(16) != b"SQLite format 3\x00":
                return False
        db = sqlite3.connect(f"file:{Path(path).resolve()}?mode=ro", uri=True)
        try:
            return db.execute("SELECT v FROM job WHERE k = 'sha256'").fetchone() is not None
        finally:
            db.close()
    except (OSError, sqlite3.Error):
        return False


class Journal:
    """One job's journal file. Acknowledgements are batched in memory and flushed every
    `flush_s`; losing the last batch in a crash only widens what resume must reconcile."""

    def __init__(self, path, flush_s=0.05):
        self.path = Path(path)
        self.db = sqlite3.connect(self.path, isolation_level=None, check_same_thread=False)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(SCHEMA)
        self.flush_s = flush_s
        self._acked = []
        self._last_flush = time.monotonic()
        self.planner_blocks = None  # total planner blocks, from [OPT:…] when known

    # -- creation and checks -------------------------------------------------
    @classmethod
    def create(cls, path, job_path, lines):
        """A fresh journal for `job_path` with `lines` = [(source line, text)], replacing an earlier journal at
        `path`, but no other file (`--journal` given the job itself had deleted it)."""
        path = Path(path)
        check_replaceable(path)
        for suffix in ("", "-wal", "-shm"):
            Path(str(path) + suffix).unlink(missing_ok=True)
        j = cls(path)
        with j.db:
            j.db.execute("BEGIN")
            j.db.executemany("INSERT INTO job VALUES (?, ?)", [
                ("job", str(Path(job_path).resolve())), ("sha256", file_digest(job_path)),
                ("lines", str(len(lines))), ("created", str(time.time()))])
            j.db.executemany("INSERT INTO line VALUES (?, ?, ?, ?, ?)",
                             [(i, src, text, int(bool(_MOTION.search(text))), PENDING)
                              for i, (src, text) in enumerate(lines)])
            j.db.execute("COMMIT")
        return j

    @classmethod
    def open_for(cls, path, job_path):
        path = Path(path)
        if not path.is_file():
            raise InputError(path, None, "no journal for this job (was it sent with kerf send?)")
        j = cls(path)
        meta = dict(j.db.execute("SELECT k, v FROM job"))
        if "sha256" not in meta:
            raise InputError(path, None, "not a kerf job journal")
        if meta["sha256"] != file_digest(job_path):
            raise InputError(path, None, f"journal is of another job ({meta.get('job')}), not {job_path}")
        return j

    def meta(self, key):
        row = self.db.execute("SELECT v FROM job WHERE k = ?", (key,)).fetchone()
        return row[0] if row else None

    def set_meta(self, key, value):
        self.db.execute("INSERT OR REPLACE INTO job VALUES (?, ?)", (key, str(value)))

    # -- state changes -------------------------------------------------------
    def mark_sent(self, keys):
        if keys:
            self.flush()
            self.db.execute("UPDATE line SET state = ? WHERE idx BETWEEN ? AND ? AND state < ?",
                            (SENT, min(keys), max(keys), SENT))

    def mark_acked(self, key):
        self._acked.append(key)
        if time.monotonic() - self._last_flush > self.flush_s:
            self.flush()

    def flush(self):
        if self._acked:
            lo, hi = min(self._acked), max(self._acked)
            self.db.execute("UPDATE line SET state = ? WHERE idx BETWEEN ? AND ? AND state < ?", (ACKED, lo, hi, ACKED))
            self._acked.clear()
        self._last_flush = time.monotonic()

    def note_status(self, status):
        """Record the machine state; advance 'done' from the planner count (Bf) when it is known."""
        self.set_meta("last_status", json.dumps(status))
        if status.get("state") == "Idle":
            self.flush()
            self.db.execute("UPDATE line SET state = ? WHERE state = ?", (DONE, ACKED))
            return
        bf = status.get("Bf")
        if not bf or self.planner_blocks is None:
            return
        in_use = max(0, self.planner_blocks - int(bf[0]))
        self.flush()
        # The last `in_use` acknowledged motion lines may still wait in the planner, and one more
        # may still be running from the segment buffer; every acknowledged line before them is done.
        rows = self.db.execute("SELECT idx FROM line WHERE state = ? AND motion = 1 ORDER BY idx DESC LIMIT ?",
                               (ACKED, in_use + 1)).fetchall()
        if len(rows) == in_use + 1:
            self.db.execute("UPDATE line SET state = ? WHERE state = ? AND idx < ?", (DONE, ACKED, rows[-1][0]))

    def mark_all_done(self):
        self.flush()
        self.db.execute("UPDATE line SET state = ? WHERE state >= ?", (DONE, SENT))
        self.set_meta("finished", time.time())

    def mark_done_through(self, idx):
        self.db.execute("UPDATE line SET state = ? WHERE idx <= ?", (DONE, idx))

    def mark_pending_from(self, idx):
        self.db.execute("UPDATE line SET state = ? WHERE idx >= ?", (PENDING, idx))

    def event(self, kind, detail=""):
        self.db.execute("INSERT INTO event VALUES (?, ?, ?)", (time.time(), kind, detail))

    # -- queries -------------------------------------------------------------
    def lines(self):
        return self.db.execute("SELECT idx, src, text, state FROM line ORDER BY idx").fetchall()

    def counts(self):
        self.flush()
        return {STATE_NAMES[s]: n for s, n in self.db.execute("SELECT state, count(*) FROM line GROUP BY state")}

    def last_with_state(self, state):
        row = self.db.execute("SELECT max(idx) FROM line WHERE state >= ?", (state,)).fetchone()
        return -1 if row[0] is None else row[0]

    def close(self):
        self.flush()
        self.db.close()
