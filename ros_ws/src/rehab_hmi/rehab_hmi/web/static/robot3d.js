// The robot in 3D (three.js + urdf-loader, served locally from node_modules): the URDF the plant publishes
// (/robot_description, GET /api/robot) or the one a session's bag recorded, posed by the same joint angles the
// plots show — live from the live channel, or replayed over a finished session's bag on its results page.
// A mesh the page cannot fetch (package:// and file:// URIs: nothing is fetched from outside this server) is
// replaced by simple link geometry: a rod from each link's frame to each of its child joints, a ball at every
// joint.
import * as THREE from "three";
import URDFLoader from "urdf-loader";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

const DEG = Math.PI / 180;
const ROD = 0.025;      // the simple geometry's rod radius [m]
const REDRAW_MS = 66;   // at most ~15 drawings a second, as the plots (a software WebGL costs the CPU the loop shares)

class RobotView {
  constructor(el, urdfText) {
    this.el = el;
    this.unresolved = [];
    const loader = new URDFLoader();
    loader.parseCollision = false;
    loader.loadMeshCb = (path, _manager, _material, done) => { this.unresolved.push(path); done(new THREE.Object3D()); };
    this.robot = loader.parse(urdfText);
    this.robot.rotation.x = -Math.PI / 2;           // ROS is z-up, three.js y-up
    this.simpleGeometry(this.unresolved.length > 0 || !this.hasVisuals());
    this.tint();
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf4f6f8);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(2, 4, 3);
    this.scene.add(sun);
    this.scene.add(this.robot);
    const w = el.clientWidth || 480, h = el.clientHeight || 360;
    this.camera = new THREE.PerspectiveCamera(40, w / h, 0.01, 100);
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setSize(w, h);
    el.appendChild(this.renderer.domElement);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener("change", () => this.render());
    this.fit();
  }

  hasVisuals() {
    let n = 0;
    this.robot.traverse((o) => { if (o.isMesh) n += 1; });
    return n > 0;
  }

  // links the URDF gives no colour (urdf-loader's default white) in a colour that shows on the light background
  tint() {
    this.robot.traverse((o) => {
      if (o.isMesh && o.material && o.material.color && o.material.color.getHex() === 0xffffff) {
        o.material = o.material.clone();
        o.material.color.setHex(0x7f9cc4);
      }
    });
  }

  simpleGeometry(on) {
    this.simple = on;
    if (!on) return;
    const mat = new THREE.MeshStandardMaterial({ color: 0x2f6db5, metalness: 0.1, roughness: 0.6 });
    const ball = new THREE.MeshStandardMaterial({ color: 0xe07b00 });
    for (const joint of Object.values(this.robot.joints)) {
      const parent = joint.parent;              // the parent link: the joint's origin is in its frame
      const d = joint.position.clone();
      const len = d.length();
      if (len > 1e-6) {
        const rod = new THREE.Mesh(new THREE.CylinderGeometry(ROD, ROD, len, 16), mat);
        rod.position.copy(d.clone().multiplyScalar(0.5));
        rod.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.clone().normalize());
        parent.add(rod);
      }
      joint.add(new THREE.Mesh(new THREE.SphereGeometry(ROD * 1.8, 16, 12), ball));
    }
  }

  fit() {
    this.robot.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(this.robot);
    const c = box.getCenter(new THREE.Vector3());
    const r = Math.max(0.3, box.getSize(new THREE.Vector3()).length());
    this.camera.position.set(c.x + 0.35 * r, c.y + 0.3 * r, c.z + 1.5 * r);   // mostly facing the URDF's x-z plane
    this.controls.target.copy(c);
    if (!this.grid) {
      this.grid = new THREE.GridHelper(2 * r, 20, 0x99a4b0, 0xd5dbe1);
      this.grid.position.set(c.x, box.min.y - 0.05, c.z);
      this.scene.add(this.grid);
      this.axes = new THREE.AxesHelper(0.15);        // the base frame: x red, y green, z blue (URDF)
      this.robot.add(this.axes);
    }
    this.controls.update();
    this.render();
  }

  // joint names and angles [rad] (or [deg] with deg = true); unknown names are skipped
  pose(names, values, deg) {
    if (!names || !values) return;
    for (let i = 0; i < names.length; i++) {
      const v = values[i];
      if (v === null || v === undefined || !this.robot.joints[names[i]]) continue;
      this.robot.setJointValue(names[i], deg ? v * DEG : v);
    }
    this.redraw();
  }

  // draw soon, at most every REDRAW_MS
  redraw() {
    if (this.pending) return;
    const wait = Math.max(0, REDRAW_MS - (performance.now() - (this.drawnAt || 0)));
    this.pending = setTimeout(() => { this.pending = null; this.render(); }, wait);
  }

  angle(name) { const j = this.robot.joints[name]; return j ? j.angle : null; }

  // a link's origin in the robot's own (URDF, z-up) frame
  linkPosition(name) {
    const link = this.robot.links[name];
    if (!link) return null;
    this.robot.updateMatrixWorld(true);
    const p = link.getWorldPosition(new THREE.Vector3());
    this.robot.worldToLocal(p);
    return [p.x, p.y, p.z];
  }

  // how many of the canvas's pixels show the robot (not the background; the grid and axes hidden)
  drawnPixels() {
    this.grid.visible = this.axes.visible = false;
    this.render();
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    let n = 0;
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - 0xf4) + Math.abs(px[i + 1] - 0xf6) + Math.abs(px[i + 2] - 0xf8) > 24) n += 1;
    }
    this.grid.visible = this.axes.visible = true;
    this.render();
    return n;
  }

  render() { this.drawnAt = performance.now(); this.renderer.render(this.scene, this.camera); }
}

function note(text) {
  const el = document.getElementById("robot3d-note");
  if (el) el.textContent = text;
}

async function start() {
  const el = document.getElementById("robot3d");
  if (!el) return;
  const replay = el.dataset.replay === "1";
  let urdf = null, series = null;
  if (replay) {
    series = await window.rehabSeries;
    urdf = series && series.urdf;
  } else {
    // the plant latches its description once it runs: ask until there is one
    for (;;) {
      const r = await fetch("/api/robot", { credentials: "same-origin", cache: "no-store" });
      if (r.ok) { urdf = (await r.json()).urdf; break; }
      if (r.status !== 404) break;
      note("no robot description yet (no plant in the graph): waiting for one");
      await new Promise((ok) => setTimeout(ok, 2000));
    }
  }
  if (!urdf) { note(replay ? "no robot description in this session's bag" : "no robot description yet (no plant in the graph)"); return; }
  const view = new RobotView(el, urdf);
  window.rehab.robot3d = view;
  const simple = view.simple ? (view.unresolved.length ? `${view.unresolved.length} mesh(es) not resolved: simple link geometry shown`
                                                        : "no visual geometry in the URDF: simple link geometry shown") : "";
  note(simple);
  el.dataset.ready = "1";
  if (!replay) {
    window.rehab.onFrame((f) => { if (f.joints && f.q_deg) view.pose(f.joints, f.q_deg, true); });
    return;
  }
  if (!series.t || !series.q_all_deg) { note("no joint angles in this session's bag"); return; }
  const slider = document.getElementById("robot3d-time"), play = document.getElementById("robot3d-play");
  const label = document.getElementById("robot3d-t");
  const at = (k) => {
    view.pose(series.joints, series.q_all_deg.map((q) => q[k]), true);
    label.textContent = series.t[k].toFixed(2) + " s";
    slider.value = k;
  };
  slider.max = series.t.length - 1;
  slider.addEventListener("input", () => at(Number(slider.value)));
  let timer = null;
  play.addEventListener("click", () => {
    if (timer) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
    play.textContent = "pause";
    const t0 = performance.now(), k0 = Number(slider.value), s0 = series.t[k0];
    timer = setInterval(() => {
      const s = s0 + (performance.now() - t0) / 1000;
      let k = Number(slider.value);
      while (k < series.t.length - 1 && series.t[k + 1] <= s) k += 1;
      at(k);
      if (k >= series.t.length - 1) { clearInterval(timer); timer = null; play.textContent = "play"; }
    }, 33);
  });
  at(0);
}

start().catch((err) => note("3D view failed: " + err));
