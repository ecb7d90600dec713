// The results pages: a patient's ROM and peak force over their sessions (from the database), and one
// session's angle and force over time (from its bag).
"use strict";
(() => {
  const width = () => Math.min(1100, document.querySelector("main").clientWidth - 20);
  const hist = document.getElementById("plot-history");
  if (hist) {
    const rows = JSON.parse(hist.dataset.history).filter((r) => r.rom_min !== null);
    const x = rows.map((_, i) => i + 1);
    new uPlot({ title: "ROM reached and peak force per session", width: width(), height: 260,
                scales: { x: { time: false } },
                series: [{ label: "session #" }, { label: "ROM min [deg]", stroke: "#1f77b4" },
                         { label: "ROM max [deg]", stroke: "#2ca02c" },
                         { label: "peak force [N]", stroke: "#ff7f0e", scale: "N" }],
                axes: [{ label: "session" }, { label: "deg" }, { side: 1, scale: "N", label: "N" }] },
              [x, rows.map((r) => r.rom_min), rows.map((r) => r.rom_max), rows.map((r) => r.force)], hist);
  }
  const one = document.getElementById("plot-session-angle");
  if (one) {
    // shared with the 3D replay (robot3d.js): the bag is read once
    window.rehabSeries = fetch("/api/results/" + one.dataset.session + "/series", { credentials: "same-origin" })
      .then((r) => r.json());
    window.rehabSeries.then((d) => {
        const note = document.getElementById("series-note");
        if (!d.t) { note.textContent = d.note || "no bag data"; return; }
        note.textContent = d.note || "";
        new uPlot({ title: d.joint + ": desired vs actual", width: width(), height: 240, scales: { x: { time: false } },
                    series: [{ label: "t [s]" }, { label: "desired [deg]", stroke: "#888", dash: [6, 4] },
                             { label: "actual [deg]", stroke: "#1f77b4" }] }, [d.t, d.qd_deg, d.q_deg], one);
        new uPlot({ title: d.joint + " " + d.sensor, width: width(), height: 200, scales: { x: { time: false } },
                    series: [{ label: "t [s]" }, { label: d.sensor, stroke: "#ff7f0e" }] },
                  [d.tf, d.force_n], document.getElementById("plot-session-force"));
      });
  }
})();
