"""What the patient and session commands share: the database argument and
the sessions table (one module, so the two commands do not import each other)."""
from __future__ import annotations


def add_db_argument(p) -> None:
    p.add_argument("--db", default=None, help="database file (default: REHAB_DB or $XDG_DATA_HOME/rehab/rehab.db)")


def open_db(args):
    from rehab_hmi.core.database import Database

    return Database(args.db)


def format_sessions(rows) -> str:
    head = (f"{'id':>4} {'patient':<10} {'exercise':<16} {'movement':<13} {'started':<25} {'outcome':<10} "
            f"{'ROM deg':>13} {'peak N':>7} {'peak deg/s':>10} {'reps':>4} {'stops':>5}")
    lines = [head]
    for s in rows:
        rom = (f"{s['rom_min_deg']:.1f}..{s['rom_max_deg']:.1f}" if s.get("rom_min_deg") is not None else "-")
        pk = f"{s['peak_force_n']:.1f}" if s.get("peak_force_n") is not None else "-"
        sp = f"{s['peak_speed_deg_s']:.1f}" if s.get("peak_speed_deg_s") is not None else "-"
        reps = s["repetitions"] if s.get("repetitions") is not None else "-"
        lines.append(f"{s['id']:>4} {s['patient_id']:<10} {s['exercise']:<16} {s['movement']:<13} "
                     f"{s['started_at']:<25} {s['outcome']:<10} {rom:>13} {pk:>7} {sp:>10} {reps:>4} "
                     f"{s['n_stops']:>5}")
    return "\n".join(lines)
