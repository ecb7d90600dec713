"""Join the session's streams on their stamps, in chunks, in bounded memory.

``/joint_states`` rows are matched with the rows of the partner streams —
reference, command, patient torque, applied torque — that carry the *same
stamp* (exact integer nanoseconds: the graph stamps step k of the plant with
k × period and every message answering it with that stamp). Duplicated
stamps keep their first message. Rows are final once the newest state stamp
is ``lag_ns`` past them; a state arriving later than that for an already
final stamp is counted in ``late_messages`` and left out.

The applied torque. The plant publishes, in the state of step k + 1, the
effort it applied over step k (the command answering state k after
saturation, or its hold torque when it rejected the command). So the applied
torque of state k is the effort of the *next* state message: the ``applied``
partner stream is that effort keyed by the previous state stamp. The last
state has none (no step followed it), nor has a state that arrived out of
stamp order.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["PARTNERS", "FinalRows", "Partner", "StampJoin", "applied_torque"]

#: partner streams matched to the states; "applied" is derived from the states themselves
PARTNERS = ("ref", "cmd", "patient", "applied")
#: partners whose match counts the analysis reports (``pairing``)
COUNTED = ("ref", "cmd", "patient")


def applied_torque(ns: NDArray[np.int64], effort: NDArray[Any], prev_ns: int | None = None
                   ) -> tuple[NDArray[np.int64], NDArray[Any]]:
    """The applied torque the states carry, keyed by the stamp of the state each answers.

    Args:
        ns: state stamps [ns], increasing and unique; effort: their effort (n, J).
        prev_ns: the stamp of the state before the first (None: there is none).

    Returns:
        (stamps, effort): each state's effort under the previous state's stamp.
    """
    keys = np.concatenate(([prev_ns or 0], ns[:-1]))
    if prev_ns is None:  # the first state: no step before it
        return keys[1:], effort[1:]
    return keys, effort


class _Pending:
    """Rows of one stream not yet final, in arrival order; column 'ns' is the stamp."""

    def __init__(self) -> None:
        self.parts: list[dict[str, Any]] = []

    def add(self, cols: dict[str, Any]) -> None:
        if len(cols["ns"]):
            self.parts.append(cols)

    def take(self, wm_ns: int | None) -> dict[str, Any] | None:
        """Remove and return the rows with stamp ≤ ``wm_ns`` (all with None)."""
        if not self.parts:
            return None
        if len(self.parts) == 1:
            allc = self.parts[0]
        else:
            allc = {k: _concat([p[k] for p in self.parts]) for k in self.parts[0]}
        self.parts = []
        if wm_ns is None:
            return allc
        sel = allc["ns"] <= wm_ns
        if sel.all():
            return allc
        self.add({k: _pick(v, ~sel) for k, v in allc.items()})
        if not sel.any():
            return None
        return {k: _pick(v, sel) for k, v in allc.items()}


def _concat(items: list[Any]) -> Any:
    if isinstance(items[0], np.ndarray):
        return np.concatenate(items)
    out: list[Any] = []
    for it in items:
        out.extend(it)
    return out


def _pick(v: Any, mask: NDArray[np.bool_]) -> Any:
    if isinstance(v, np.ndarray):
        return v[mask]
    return [v[i] for i in np.nonzero(mask)[0]]


_EMPTY = np.zeros(0, dtype=np.intp)


@dataclass
class Partner:
    """The rows of one partner stream that share a final state stamp."""

    #: index into the final state rows
    at: NDArray[np.intp]
    #: index into ``rows`` of the same match
    idx: NDArray[np.intp]
    rows: dict[str, Any] | None

    def column(self, key: str, n: int, joints: int | None = None, fill: float = np.nan) -> NDArray[Any]:
        """Column ``key`` on the n state rows (``fill`` where unmatched); (n, joints) with ``joints``."""
        shape = (n,) if joints is None else (n, joints)
        dtype = np.float64 if np.isnan(fill) else np.int64
        out = np.full(shape, fill, dtype=dtype)
        if self.rows is not None and self.at.size:
            out[self.at] = self.rows[key][self.idx]
        return out


@dataclass
class FinalRows:
    """Final state rows (unique stamps, increasing) and their partners."""

    ns: NDArray[np.int64]
    q: NDArray[np.float64]
    qdot: NDArray[np.float64]
    effort: NDArray[np.float64]
    partners: dict[str, Partner]


class StampJoin:
    """Pending rows of the state and partner streams, finalised by stamp watermark."""

    def __init__(self, lag_ns: int) -> None:
        self.lag_ns = lag_ns
        self._pend = {k: _Pending() for k in ("state", *PARTNERS)}
        self.max_state_ns: int | None = None
        self._last_state_ns = np.iinfo(np.int64).min
        self._last_wm: int | None = None
        self._prev_added_ns: int | None = None
        self.late_messages = 0
        self.duplicate_stamps = 0
        self.matched = dict.fromkeys(COUNTED, 0)
        self.unmatched = dict.fromkeys(COUNTED, 0)

    def add_state(self, ns: NDArray[np.int64], q: NDArray[Any], qdot: NDArray[Any], effort: NDArray[Any]) -> None:
        """State rows; also the applied-torque rows they carry (keyed by the previous stamp)."""
        if ns.size == 0:
            return
        self._pend["state"].add({"ns": ns, "q": q, "qdot": qdot, "eff": effort})
        top = int(ns.max())
        self.max_state_ns = top if self.max_state_ns is None else max(self.max_state_ns, top)
        order = np.argsort(ns, kind="stable")
        s, eff = ns[order], np.asarray(effort)[order]
        keep = np.ones(s.size, dtype=bool)
        keep[1:] = s[1:] != s[:-1]
        if self._prev_added_ns is not None:
            keep &= s > self._prev_added_ns
        s, eff = s[keep], eff[keep]
        if s.size == 0:
            return
        keys, eff = applied_torque(s, eff, self._prev_added_ns)
        self._prev_added_ns = int(s[-1])
        self._pend["applied"].add({"ns": keys, "tau": eff})

    def add(self, key: str, cols: dict[str, Any]) -> None:
        """Rows of partner ``key``: columns with the stamps in ``ns``."""
        self._pend[key].add(cols)

    def watermark(self) -> int | None:
        """The new watermark (newest state stamp − lag), or None if it did not advance."""
        if self.max_state_ns is None:
            return None
        wm = self.max_state_ns - self.lag_ns
        if self._last_wm is not None and wm <= self._last_wm:
            return None
        self._last_wm = wm
        return wm

    def take(self, wm: int | None) -> FinalRows | None:
        """The state rows with stamp ≤ ``wm`` (all with None) and their partners."""
        st = self._pend["state"].take(wm)
        if st is None:
            return None
        ns_all = st["ns"]
        ns, first = np.unique(ns_all, return_index=True)
        self.duplicate_stamps += int(ns_all.size - ns.size)
        fresh = ns > self._last_state_ns
        self.late_messages += int((~fresh).sum())
        ns, first = ns[fresh], first[fresh]
        partners = {key: self._match(key, ns, wm) for key in PARTNERS}
        if ns.size == 0:
            return None
        self._last_state_ns = int(ns[-1])
        return FinalRows(ns, st["q"][first], st["qdot"][first], st["eff"][first], partners)

    def _match(self, key: str, ns: NDArray[np.int64], wm: int | None) -> Partner:
        rows = self._pend[key].take(wm)
        if rows is None:
            return Partner(_EMPTY, _EMPTY, None)
        rns, first = np.unique(rows["ns"], return_index=True)
        _, ia, ib = np.intersect1d(ns, rns, assume_unique=True, return_indices=True)
        if key in self.matched:
            self.matched[key] += int(ia.size)
            self.unmatched[key] += int(rows["ns"].size - ia.size)
        return Partner(ia, first[ib], rows)
