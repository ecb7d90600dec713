"""rehab patient add|list|show: the therapist's patient records (pseudonymous).

    rehab patient add --weight 80 --height 1.80 --age 23 --tone 4 [--calf 0.55] [--name NAME] [--id ID]
    rehab patient list
    rehab patient show ID

The database is ``--db PATH`` or REHAB_DB or ``$XDG_DATA_HOME/rehab/rehab.db``.
"""
from __future__ import annotations

import sys

from rehab_tools.hmi_db import add_db_argument, open_db


def cmd_add(args) -> int:
    from rehab_hmi.core.profile import ProfileError, make_profile
    from rehab_hmi.core.rules import RuleError, load_rules

    try:
        rules = load_rules(args.rules)
        prof = make_profile(mass_kg=args.weight, height_m=args.height, age_years=args.age, muscle_tone=args.tone,
                            side=args.side, name=args.name or "", thigh_length_m=args.thigh, calf_length_m=args.calf,
                            patient_id=args.id, max_mass_kg=rules.data["device"]["max_patient_mass_kg"])
    except (ProfileError, RuleError) as exc:
        print(f"rehab patient add: refused: {exc}", file=sys.stderr)
        return 2
    with open_db(args) as db:
        try:
            db.add_patient(prof)
        except ValueError as exc:
            print(f"rehab patient add: refused: {exc}", file=sys.stderr)
            return 2
    allowed = ", ".join(rules.exercises_for_tone(prof.muscle_tone))
    print(f"added patient {prof.patient_id}: {prof.mass_kg:g} kg, {prof.height_m:g} m, {prof.age_years:g} y, "
          f"{prof.side} leg, muscle tone {prof.muscle_tone} -> {allowed}")
    return 0


def format_patients(rows) -> str:
    head = f"{'id':<12} {'name':<16} {'age':>4} {'height m':>8} {'weight kg':>9} {'thigh m':>7} {'calf m':>6} " \
           f"{'side':<5} {'tone':>4} {'sessions':>8}  created"
    lines = [head]
    for p, created, n in rows:
        lines.append(f"{p.patient_id:<12} {p.name[:16]:<16} {p.age_years:>4g} {p.height_m:>8.2f} {p.mass_kg:>9.1f} "
                     f"{p.thigh_m:>7.3f} {p.calf_m:>6.3f} {p.side:<5} {p.muscle_tone:>4} {n:>8}  {created}")
    return "\n".join(lines)


def cmd_list(args) -> int:
    with open_db(args) as db:
        rows = db.patients()
    print(format_patients(rows) if rows else "no patients yet (rehab patient add ...)")
    return 0


def cmd_show(args) -> int:
    from rehab_hmi.core.rules import load_rules

    with open_db(args) as db:
        p = db.patient(args.id)
        if p is None:
            print(f"rehab patient show: unknown patient {args.id}", file=sys.stderr)
            return 2
        sessions = db.sessions(args.id)
    rules = load_rules(args.rules)
    print(f"patient {p.patient_id}{' (' + p.name + ')' if p.name else ''}")
    print(f"  age {p.age_years:g} y, height {p.height_m:.2f} m, weight {p.mass_kg:.1f} kg, {p.side} leg")
    print(f"  thigh {p.thigh_m:.3f} m{'' if p.thigh_length_m else ' (Winter)'}, calf {p.calf_m:.3f} m"
          f"{'' if p.calf_length_m else ' (Winter)'}")
    print(f"  muscle tone {p.muscle_tone}: {rules.data['muscle_tone'][p.muscle_tone]['description']} -> "
          f"{', '.join(rules.exercises_for_tone(p.muscle_tone))}")
    print(f"  sessions: {len(sessions)}")
    from rehab_tools.hmi_db import format_sessions

    if sessions:
        print(format_sessions(sessions))
    return 0


def register(sub) -> None:
    p = sub.add_parser("patient", help="patient records: add, list, show")
    ps = p.add_subparsers(dest="patient_command", required=True)
    a = ps.add_parser("add", help="add a patient (pseudonymous id; name optional)")
    a.add_argument("--weight", type=float, required=True, help="body mass [kg] (the device takes up to 100 kg)")
    a.add_argument("--height", type=float, required=True, help="height [m]")
    a.add_argument("--age", type=float, required=True, help="age [years]")
    a.add_argument("--tone", type=int, required=True, help="muscle tone score 0..5 (akdogan2011 Table 1)")
    a.add_argument("--side", default="right", choices=("left", "right"))
    a.add_argument("--thigh", type=float, default=None, help="thigh length [m] (default: Winter's 0.245 H)")
    a.add_argument("--calf", type=float, default=None, help="calf length to the sensor [m] (default: Winter's 0.246 H)")
    a.add_argument("--name", default=None, help="optional name (stored in the database)")
    a.add_argument("--id", default=None, help="pseudonymous id (default: random P-xxxxxxxx)")
    for q in (a,):
        q.set_defaults(func=cmd_add)
    lst = ps.add_parser("list", help="list the patients")
    lst.set_defaults(func=cmd_list)
    s = ps.add_parser("show", help="one patient and their sessions")
    s.add_argument("id")
    s.set_defaults(func=cmd_show)
    for q in (a, lst, s):
        add_db_argument(q)
        q.add_argument("--rules", default=None, help="rule file (default: the shipped akdogan2011 rules)")
