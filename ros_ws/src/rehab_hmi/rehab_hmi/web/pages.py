"""The screen's HTML: one function per page, every value escaped (and text
a user typed isolated in ``<bdi>``, so no direction mark in it turns the
page's own text around). Every page, the login page too, has the same
header: the navigation, the plant's safety state (from the live channel) and
the emergency stop, a form that posts to /api/estop (and is sent by script
without leaving the page)."""
from __future__ import annotations

import base64
import hashlib
import json
from html import escape
from typing import Any

from rehab_hmi.core.profile import Profile
from rehab_hmi.web.forms import FormResult, Offer

#: where the 3D view's ES modules come from (app.py serves these directories of node_modules)
IMPORTMAP = json.dumps({"imports": {"three": "/vendor/three/three.module.js", "three/examples/jsm/": "/vendor/three-jsm/",
                                    "urdf-loader": "/vendor/urdf-loader/URDFLoader.js"}})
#: the Content-Security-Policy's source for the one inline script, the import map
IMPORTMAP_CSP = "'sha256-" + base64.b64encode(hashlib.sha256(IMPORTMAP.encode()).digest()).decode() + "'"
NAV = (("/patients", "Patients"), ("/session/new", "New session"), ("/live", "Live"), ("/results", "Results"))


def e(v: Any) -> str:
    return escape("" if v is None else str(v), quote=True)


def typed(v: Any) -> str:
    """Text a user typed (a name), escaped and isolated from the page's direction."""
    return f"<bdi>{e(v)}</bdi>"


def layout(title: str, body: str, *, csrf: str | None, user: str | None, active: str = "",
           scripts: tuple[str, ...] = (), robot3d: bool = False) -> str:
    nav = "".join(f'<a href="{href}" class="{"active" if href == active else ""}">{e(label)}</a>'
                  for href, label in NAV)
    estop = (f'<form method="post" action="/api/estop" class="estop-form" id="estop-form">'
             f'<input type="hidden" name="csrf" value="{e(csrf or "")}">'
             f'<button type="submit" id="estop" class="estop" title="emergency stop: brakes on, torque off">'
             f'EMERGENCY STOP</button></form>'
             f'<div class="safety" id="safety-badge" data-state="unknown">plant: <b id="safety-state">–</b> '
             f'<span id="safety-reason"></span></div>')
    who = (f'<form method="post" action="/logout" class="logout"><input type="hidden" name="csrf" value="{e(csrf)}">'
           f'<span>{typed(user)}</span> <button type="submit">log out</button></form>') if user and csrf else ""
    js = "".join(f'<script src="{src}"></script>' for src in scripts)
    if robot3d:
        js += f'<script type="importmap">{IMPORTMAP}</script><script type="module" src="/static/robot3d.js"></script>'
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta name="viewport" content="width=device-width, initial-scale=1">
<title>{e(title)} — rehab</title><link rel="stylesheet" href="/vendor/uplot/uPlot.min.css">
<link rel="stylesheet" href="/static/style.css"></head>
<body data-csrf="{e(csrf or '')}">
<header><div class="brand">Physiotherobot</div><nav>{nav}</nav>{who}{estop}</header>
<div id="command-result" class="command-result" role="status"></div>
<main><h1>{e(title)}</h1>{body}</main>
<script src="/vendor/uplot/uPlot.iife.min.js"></script><script src="/static/app.js"></script>{js}
</body></html>"""


def field(name: str, label: str, form: FormResult | None, *, kind: str = "text", hint: str = "",
          options: tuple[tuple[str, str], ...] | None = None, readonly: bool = False) -> str:
    value = form.values.get(name, "") if form else ""
    err = form.errors.get(name) if form else None
    if options is not None:
        inner = "".join(f'<option value="{e(v)}"{" selected" if v == value else ""}>{e(t)}</option>'
                        for v, t in options)
        control = f'<select name="{e(name)}" id="f-{e(name)}">{inner}</select>'
    else:
        control = (f'<input type="{kind}" name="{e(name)}" id="f-{e(name)}" value="{e(value)}"'
                   f'{" readonly" if readonly else ""}{" step=any" if kind == "number" else ""}>')
    msg = f'<span class="error" id="err-{e(name)}">{e(err)}</span>' if err else ""
    hint_html = f'<small>{e(hint)}</small>' if hint else ""
    return (f'<div class="field{" invalid" if err else ""}"><label for="f-{e(name)}">{e(label)}</label>'
            f'{control}{msg}{hint_html}</div>')


def login_page(error: str = "", next_url: str = "/patients") -> str:
    msg = f'<p class="error" id="login-error">{e(error)}</p>' if error else ""
    body = (f'<form method="post" action="/login" class="card">{msg}'
            f'<input type="hidden" name="next" value="{e(next_url)}">'
            f'<div class="field"><label for="f-user">user</label><input name="user" id="f-user" value="therapist"></div>'
            f'<div class="field"><label for="f-password">password</label>'
            f'<input type="password" name="password" id="f-password"></div>'
            f'<button type="submit" id="login">log in</button></form>')
    return layout("Log in", body, csrf=None, user=None)


def patient_fields(form: FormResult | None, editing: bool) -> str:
    tones = tuple((str(i), str(i)) for i in range(6))
    return "".join((
        field("patient_id", "patient id", form, hint="pseudonymous; empty = a random P-xxxxxxxx", readonly=editing),
        field("name", "name (optional)", form),
        field("age_years", "age [years]", form, kind="number"),
        field("height_m", "height [m]", form, kind="number"),
        field("mass_kg", "weight [kg]", form, kind="number", hint="the device takes up to 100 kg"),
        field("muscle_tone", "muscle tone 0..5", form, options=tones, hint="akdogan2011 Table 1"),
        field("side", "leg", form, options=(("right", "right"), ("left", "left"))),
        field("thigh_length_m", "thigh length [m]", form, kind="number", hint="empty = Winter's 0.245 H"),
        field("calf_length_m", "calf length to the sensor [m]", form, kind="number", hint="empty = Winter's 0.246 H"),
    ))


def patients_page(rows: list[tuple[Profile, str, int]], form: FormResult | None, csrf: str, user: str,
                  notice: str = "", allowed: dict[int, list[str]] | None = None) -> str:
    trs = "".join(
        f'<tr data-patient="{e(p.patient_id)}"><td>{e(p.patient_id)}</td><td>{typed(p.name)}</td><td>{p.age_years:g}</td>'
        f'<td>{p.height_m:.2f}</td><td>{p.mass_kg:.1f}</td><td>{p.muscle_tone}</td><td>{e(p.side)}</td><td>{n}</td>'
        f'<td>{e(", ".join((allowed or {}).get(p.muscle_tone, [])))}</td>'
        f'<td><a href="/patients/{e(p.patient_id)}/edit">edit</a> · '
        f'<a href="/session/new?patient={e(p.patient_id)}">new session</a> · '
        f'<a href="/results?patient={e(p.patient_id)}">results</a></td></tr>' for p, _created, n in rows)
    table = (f'<table id="patients"><tr><th>id</th><th>name</th><th>age</th><th>height m</th><th>weight kg</th>'
             f'<th>tone</th><th>leg</th><th>sessions</th><th>exercises allowed</th><th></th></tr>{trs}</table>'
             if rows else '<p id="no-patients">no patients yet</p>')
    note = f'<p class="notice" id="notice">{e(notice)}</p>' if notice else ""
    body = (f'{note}{table}<h2>Add a patient</h2><form method="post" action="/patients" class="card" id="add-patient">'
            f'<input type="hidden" name="csrf" value="{e(csrf)}">{patient_fields(form, False)}'
            f'<button type="submit" id="add">add patient</button></form>')
    return layout("Patients", body, csrf=csrf, user=user, active="/patients")


def edit_patient_page(pid: str, form: FormResult, csrf: str, user: str) -> str:
    body = (f'<form method="post" action="/patients/{e(pid)}/edit" class="card" id="edit-patient">'
            f'<input type="hidden" name="csrf" value="{e(csrf)}">{patient_fields(form, True)}'
            f'<button type="submit" id="save">save</button></form>')
    return layout(f"Edit patient {pid}", body, csrf=csrf, user=user, active="/patients")


def new_session_page(patients: list[Profile], prof: Profile | None, off: Offer | None, form: FormResult | None,
                     csrf: str, user: str, graph: dict[str, Any]) -> str:
    pick = "".join(f'<option value="{e(p.patient_id)}"{" selected" if prof and p.patient_id == prof.patient_id else ""}>'
                   f'{e(p.patient_id)}{" — " + e(p.name) if p.name else ""} (tone {p.muscle_tone})</option>'
                   for p in patients)
    chooser = (f'<form method="get" action="/session/new" class="inline"><label for="f-patient">patient</label>'
               f'<select name="patient" id="f-patient" class="autosubmit"><option value="">—</option>{pick}'
               f'</select><noscript><button>choose</button></noscript></form>')
    if prof is None or off is None:
        return layout("New session", chooser + "<p>Choose a patient.</p>", csrf=csrf, user=user, active="/session/new")
    exercises = tuple((ex, ex) for ex in off.allowed)
    movements = tuple((mv, mv) for mv in off.defaults if mv != "repetitions")
    refusal = (f'<div class="refusal" id="refusal"><b>Refused by the rule engine:</b> {e(form.refusal)}</div>'
               if form and form.refusal else "")
    refused = "".join(f'<li><b>{e(ex)}</b> on {e(mv)}: {e(why)}</li>' for ex, mv, why in off.refused)
    g = (f'<p class="graph" id="graph">graph: {"running for " + e(graph.get("patient")) if graph.get("running") else "not running"}'
         f'{" — " + e(graph.get("note")) if graph.get("note") else ""}</p>')
    body = (
        f'{chooser}{g}<p>Patient {e(prof.patient_id)}: {prof.mass_kg:g} kg, {prof.height_m:.2f} m, muscle tone '
        f'{prof.muscle_tone}.</p>{refusal}'
        f'<form method="post" action="/session/new" class="card" id="new-session" '
        f'data-allowed="{e(json.dumps(off.allowed))}" data-defaults="{e(json.dumps(off.defaults))}">'
        f'<input type="hidden" name="csrf" value="{e(csrf)}"><input type="hidden" name="patient" '
        f'value="{e(prof.patient_id)}">'
        + field("exercise", "exercise", form, options=exercises, hint="only what this muscle tone allows")
        + field("movement", "limb / movement", form, options=movements, hint="only what the device does for it")
        + field("level", "isotonic resistance level", form, options=(("", "—"),) + tuple((lv, lv) for lv in off.levels))
        + field("rom_start_deg", "ROM start [deg]", form, kind="number", hint="empty = the rules' default")
        + field("rom_end_deg", "ROM end [deg]", form, kind="number")
        + field("speed_deg_s", "speed [deg/s]", form, kind="number", hint="empty = the rules' default")
        + field("repetitions", "repetitions", form, kind="number", hint=f"empty = {off.defaults['repetitions']}")
        + field("load_kg", "isometric load [kg]", form, kind="number")
        + f'<button type="submit" id="start">start exercise</button></form>'
        f'<h2>Not offered to this patient</h2><ul class="refused" id="refused-list">{refused}</ul>')
    return layout("New session", body, csrf=csrf, user=user, active="/session/new")


def live_page(csrf: str, user: str, graph: dict[str, Any]) -> str:
    state = "running for " + e(graph.get("patient")) if graph.get("running") else "not running"
    body = f"""<p id="graph">graph: {state}</p>
<div class="controls"><button id="pause" data-command="pause">pause (hold)</button>
<button id="stop" data-command="stop">stop</button><button id="reset" data-command="reset">reset</button></div>
<div class="status" id="status"><span>t <b id="st-t">–</b> s</span><span>exercise <b id="st-exercise">–</b></span>
<span>phase <b id="st-phase">–</b></span><span>repetition <b id="st-rep">–</b></span><span>law <b id="st-law">–</b></span>
<span>method <b id="st-method">–</b></span><span>PSTIL ρ <b id="st-rho">–</b> level <b id="st-level">–</b></span>
<span>frames <b id="st-frames">0</b></span></div>
<div class="live-grid"><div class="robot3d-card"><div id="robot3d" class="robot3d"></div><p id="robot3d-note" class="note"></p></div>
<div class="plots"><div id="plot-angles" class="plot"></div><div id="plot-forces" class="plot"></div>
<div id="plot-torques" class="plot"></div></div></div>"""
    return layout("Live session", body, csrf=csrf, user=user, active="/live", scripts=("/static/live.js",),
                  robot3d=True)


def _num(v: Any, fmt: str = ".1f") -> str:
    return "–" if v is None else format(v, fmt)


def results_page(patients: list[Profile], pid: str | None, sessions: list[dict[str, Any]], csrf: str,
                 user: str) -> str:
    pick = "".join(f'<option value="{e(p.patient_id)}"{" selected" if p.patient_id == pid else ""}>'
                   f'{e(p.patient_id)}</option>' for p in patients)
    chooser = (f'<form method="get" action="/results" class="inline"><label for="f-patient">patient</label>'
               f'<select name="patient" id="f-patient" class="autosubmit"><option value="">—</option>{pick}'
               f'</select></form>')
    trs = "".join(
        f'<tr data-session="{s["id"]}"><td><a href="/results/{s["id"]}">{s["id"]}</a></td><td>{e(s["exercise"])}</td>'
        f'<td>{e(s["movement"])}</td><td>{e(s["outcome"] or "running")}</td><td>{e(s["reason"])}</td>'
        f'<td>{_num(s.get("rom_min_deg"))}..{_num(s.get("rom_max_deg"))}</td><td>{_num(s.get("peak_force_n"))}</td>'
        f'<td>{_num(s.get("peak_speed_deg_s"))}</td><td>{e(s.get("repetitions"))}</td><td>{e(s.get("n_stops"))}</td>'
        f'<td>{e(s["started_at"])}</td></tr>' for s in sessions)
    table = (f'<table id="sessions"><tr><th>session</th><th>exercise</th><th>movement</th><th>outcome</th>'
             f'<th>reason</th><th>ROM reached [deg]</th><th>peak force [N]</th><th>peak speed [deg/s]</th>'
             f'<th>reps</th><th>stops</th><th>started</th></tr>{trs}</table>') if sessions else "<p>no sessions</p>"
    hist = json.dumps([{"id": s["id"], "exercise": s["exercise"], "rom_min": s.get("rom_min_deg"),
                        "rom_max": s.get("rom_max_deg"), "force": s.get("peak_force_n")} for s in sessions])
    body = (f'{chooser}{table}<h2>Across the sessions</h2><div id="plot-history" class="plot" '
            f'data-history="{e(hist)}"></div>') if pid else chooser + "<p>Choose a patient.</p>"
    return layout("Results", body, csrf=csrf, user=user, active="/results", scripts=("/static/results.js",))


def session_result_page(s: dict[str, Any], csrf: str, user: str) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        if isinstance(v, list):
            return "[" + ", ".join(fmt(x) for x in v) + "]"
        return str(v)

    params = ", ".join(f"{e(k)} {e(fmt(v))}" for k, v in (s.get("parameters") or {}).items() if v not in (None, "", 0))
    stops = "".join(f'<li>{st["t_s"]:.3f} s: category {st["category"]} ({e(st["event"])}): {e(st["reason"])}</li>'
                    for st in s.get("stops", []))
    m = s.get("metrics") or {}
    metrics = "".join(f'<tr><td>{e(k)}</td><td>{e(fmt(v))}</td></tr>' for k, v in m.items() if k not in ("phases",))
    body = f"""<table id="session" class="kv">
<tr><td>patient</td><td><a href="/results?patient={e(s['patient_id'])}">{e(s['patient_id'])}</a></td></tr>
<tr><td>exercise</td><td>{e(s['exercise'])} on {e(s['movement'])}</td></tr>
<tr><td>outcome</td><td id="outcome">{e(s['outcome'] or 'running')} {e(s['reason'])}</td></tr>
<tr><td>parameters</td><td>{params}</td></tr>
<tr><td>ROM reached</td><td>{_num(s.get('rom_min_deg'))}..{_num(s.get('rom_max_deg'))} deg</td></tr>
<tr><td>peak force / speed</td><td>{_num(s.get('peak_force_n'))} N / {_num(s.get('peak_speed_deg_s'))} deg/s</td></tr>
<tr><td>repetitions</td><td>{e(s.get('repetitions'))}</td></tr><tr><td>bag</td><td>{e(s.get('bag_path'))}</td></tr>
</table><h2>Metrics</h2><table class="kv">{metrics}</table><h2>Stops</h2><ul>{stops or '<li>none</li>'}</ul>
<h2>From the bag</h2><p id="series-note"></p><div id="plot-session-angle" class="plot" data-session="{s['id']}"></div>
<div id="plot-session-force" class="plot"></div>
<h2>The robot, replayed</h2><div class="robot3d-card"><div id="robot3d" class="robot3d" data-replay="1"></div>
<div class="replay"><button type="button" id="robot3d-play">play</button>
<input type="range" id="robot3d-time" min="0" max="0" value="0"> <span id="robot3d-t"></span></div>
<p id="robot3d-note" class="note"></p></div>"""
    return layout(f"Session {s['id']}", body, csrf=csrf, user=user, active="/results", scripts=("/static/results.js",),
                  robot3d=True)
