// The live page: desired vs actual joint angles, the thigh and calf forces, the joint torques (uPlot, served
// locally from node_modules), and the exercise's state, at the live channel's display rate.
"use strict";
(() => {
  const SPAN_S = 10, MAX = 600;
  const colors = ["#1f77b4", "#ff7f0e", "#2ca02c"];
  let plots = null, data = null, joints = null, frames = 0;
  const width = () => Math.min(1100, (document.querySelector(".plots") || document.querySelector("main")).clientWidth - 20);
  function make(id, title, unit, labels, dashes) {
    const series = [{ label: "t [s]" }].concat(labels.map((l, i) => ({
      label: l, stroke: colors[Math.floor(i / (dashes ? 2 : 1)) % 3], width: 1.5, points: { show: false },
      dash: dashes && i % 2 === 0 ? [6, 4] : undefined })));
    return new uPlot({ title, width: width(), height: 220, series, scales: { x: { time: false } },
                       axes: [{ label: "t [s]" }, { label: unit }] },
                     [[]].concat(labels.map(() => [])), document.getElementById(id));
  }
  function setup(f) {
    joints = f.joints;
    const ang = [];
    for (const j of joints) { ang.push(j + " desired"); ang.push(j + " actual"); }
    plots = [make("plot-angles", "joint angles: desired (dashed) vs actual", "deg", ang, true),
             make("plot-forces", "interaction forces", "N", ["thigh", "calf"], false),
             make("plot-torques", "joint torques (applied)", "N m", joints, false)];
    data = plots.map((p) => p.series.map(() => []));
  }
  function push(k, values) { values.forEach((v, i) => data[k][i].push(v)); }
  const set = (id, v) => { const el = document.getElementById(id); if (el) el.textContent = v; };
  let last = 0;
  rehab.onFrame((f, history) => {
    if (f.t === undefined || !f.joints) return;
    if (!plots) setup(f);
    const ang = [f.t];
    for (let i = 0; i < joints.length; i++) { ang.push(f.qd_deg ? f.qd_deg[i] : null); ang.push(f.q_deg[i]); }
    push(0, ang);
    push(1, [f.t, f.f_thigh ?? null, f.f_calf ?? null]);
    push(2, [f.t].concat(joints.map((_, i) => (f.tau ? f.tau[i] : null))));
    for (const d of data) {
      while (d[0].length > MAX || (d[0].length && d[0][0] < f.t - SPAN_S)) for (const s of d) s.shift();
    }
    frames += 1;
    set("st-t", f.t.toFixed(2)); set("st-exercise", f.exercise || "–"); set("st-phase", f.phase || "–");
    set("st-rep", f.repetition ?? "–"); set("st-law", f.law || "–"); set("st-method", f.method || "–");
    set("st-rho", f.rho == null ? "–" : f.rho.toFixed(3)); set("st-level", f.pstil_level || "–");
    set("st-frames", frames);
    const now = performance.now();
    if (!history && now - last > 66) { last = now; plots.forEach((p, k) => p.setData(data[k])); }
  });
})();
