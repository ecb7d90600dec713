// Every page: the emergency stop (sent without leaving the page; the server sends it even when the page's
// session has ended, and the answer says plainly whether the plant confirmed it), the plant's safety state
// from the live channel, the session commands, and the new-session form's choices. Nothing is fetched from
// elsewhere.
"use strict";
const rehab = {
  csrf: document.body.dataset.csrf,
  handlers: [],
  marks: {},        // performance.now() of the last command sent and of each safety state first shown
  last: null,       // the newest frame of the live channel
  onFrame(f) { this.handlers.push(f); },
  show(text, kind, sticky) {
    const el = document.getElementById("command-result");
    if (!el) return;
    el.textContent = text; el.classList.add("shown"); el.dataset.kind = kind || "";
    clearTimeout(this._hide);
    if (!sticky) this._hide = setTimeout(() => el.classList.remove("shown"), 6000);
  },
  // the server's answer as {ok, message}, whatever it sent (JSON, or the text of a refusal)
  async answer(r) {
    const text = await r.text();
    try { const j = JSON.parse(text); if (j && typeof j.message === "string") return j; } catch (_e) { /* text */ }
    return { ok: false, message: "status " + r.status + ": " + text.slice(0, 200) };
  },
  async command(what) {
    this.marks[what] = performance.now();
    let j;
    try {
      const r = await fetch("/api/" + what, { method: "POST", headers: { "X-CSRF-Token": this.csrf || "-" },
                                              credentials: "same-origin", cache: "no-store" });
      j = await this.answer(r);
    } catch (err) { j = { ok: false, message: "the server did not answer (" + err + ")" }; }
    if (what === "estop") {
      const btn = document.getElementById("estop");
      if (btn) btn.dataset.confirmed = j.ok ? "yes" : "no";
      this.show(j.ok ? "EMERGENCY STOP CONFIRMED by the plant. " + j.message
                     : "EMERGENCY STOP NOT CONFIRMED — use the robot's own stop button. " + j.message,
                j.ok ? "confirmed" : "failed", true);
    } else {
      this.show(what + (j.ok ? ": " : " failed: ") + j.message, j.ok ? "" : "failed", !j.ok);
    }
    return j;
  },
  safety(frame) {
    const badge = document.getElementById("safety-badge");
    if (!badge || !frame.plant_state) return;
    if (badge.dataset.state !== frame.plant_state) this.marks["state_" + frame.plant_state] = performance.now();
    badge.dataset.state = frame.plant_state;
    document.getElementById("safety-state").textContent = frame.plant_state;
    document.getElementById("safety-reason").textContent = frame.plant_reason || "";
  },
  connect() {
    if (!this.csrf) return;
    const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws?csrf=" +
                             encodeURIComponent(this.csrf));
    ws.onmessage = (ev) => {
      const msg = JSON.parse(ev.data);
      const frames = msg.type === "history" ? msg.frames : [msg.frame];
      for (const f of frames) {
        this.last = f;
        this.safety(f);
        for (const h of this.handlers) h(f, msg.type === "history");
      }
    };
    ws.onclose = (ev) => {
      if (ev.code === 4001) {     // the session ended (logout, expiry): no live data until a new login
        const badge = document.getElementById("safety-badge");
        if (badge) badge.dataset.state = "unknown";
        const st = document.getElementById("safety-state");
        if (st) st.textContent = "not shown";
        const why = document.getElementById("safety-reason");
        if (why) why.textContent = "(" + (ev.reason || "session ended") + ": log in again; the emergency stop still works)";
        return;
      }
      setTimeout(() => this.connect(), 1000);
    };
  },
};
window.rehab = rehab;

const estopForm = document.getElementById("estop-form");
if (estopForm) estopForm.addEventListener("submit", (ev) => { ev.preventDefault(); rehab.command("estop"); });
for (const b of document.querySelectorAll("[data-command]")) {
  b.addEventListener("click", () => rehab.command(b.dataset.command));
}
for (const s of document.querySelectorAll("select.autosubmit")) s.addEventListener("change", () => s.form.submit());

// new session: movements the chosen exercise allows; the level and load only where they apply
const ns = document.getElementById("new-session");
if (ns) {
  const allowed = JSON.parse(ns.dataset.allowed);
  const ex = document.getElementById("f-exercise"), mv = document.getElementById("f-movement");
  const show = (name, on) => { document.getElementById("f-" + name).closest(".field").style.display = on ? "" : "none"; };
  const update = () => {
    const ok = allowed[ex.value] || [];
    for (const o of mv.options) o.disabled = !ok.includes(o.value);
    if (mv.selectedOptions.length && mv.selectedOptions[0].disabled) mv.value = ok[0];
    show("level", ex.value === "isotonic"); show("load_kg", ex.value === "isometric");
  };
  ex.addEventListener("change", update); update();
}
rehab.connect();
