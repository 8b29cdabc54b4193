// bim2scan view: labelled points (and the labelled model) with three.js (vendored, global THREE).
// The page's data: #meta (JSON) and base64 blobs #b-<name> (little-endian typed arrays).
// URL parameters: color=l1|l2|l3|instance|intensity|scan|distance, hide=<ids at the toggle
// level>, size=<px>, model=1, clip=x0,y0,z0,x1,y1,z1 (world), view=ex,ey,ez,tx,ty,tz (world),
// pick=x,y (picks the point at that pixel, as a click does), fps=1 (renders continuously and records the frame rate in <body data-fps>), ui=0 (the canvas
// alone, for pictures).
(function () {
  "use strict";
  const meta = JSON.parse(document.getElementById("meta").textContent);
  const params = new URLSearchParams(location.search);
  const origin = meta.origin;

  function blob(name, Type) {
    const el = document.getElementById("b-" + name);
    if (!el) return null;
    const s = atob(el.textContent.trim());
    const bytes = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
    return new Type(bytes.buffer);
  }
  const pos = blob("pos", Float32Array) || new Float32Array(0);
  const cls = blob("cls", Uint16Array) || new Uint16Array(0);
  const inst = blob("inst", Uint32Array) || new Uint32Array(0);
  const inten = blob("intensity", Uint16Array) || new Uint16Array(0);
  const scanId = blob("scan", Uint16Array) || new Uint16Array(0);
  const range = blob("range", Float32Array) || new Float32Array(0);
  const dist = blob("distance", Float32Array);
  const mpos = blob("mpos", Float32Array);
  const mcls = blob("mcls", Uint16Array);
  const mtri = mpos ? mpos.length / 9 : 0;
  const n = pos.length / 3;

  // Colours are written as given: no colour management, so a class colour is that exact RGB.
  THREE.ColorManagement.enabled = false;
  const host = document.getElementById("view");
  const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
  renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(host.clientWidth, host.clientHeight);
  renderer.setClearColor(0x16181d);
  renderer.localClippingEnabled = true;
  host.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  const camera = new THREE.PerspectiveCamera(50, host.clientWidth / host.clientHeight, 0.05, 1e5);
  camera.up.set(0, 0, 1);
  const controls = new THREE.OrbitControls(camera, renderer.domElement);

  // Class tables: level → id → {name, color}.
  const classes = { 1: new Map(), 2: new Map(), 3: new Map() };
  for (const c of meta.classes) classes[c.level].set(c.id, c);
  const instances = new Map(meta.instances.map((i) => [i.id, i]));
  const hex = (s) => [1, 3, 5].map((k) => parseInt(s.substr(k, 2), 16));
  const grey = [128, 128, 128];
  function classColor(level, id) {
    const c = classes[level].get(id);
    return c ? hex(c.color) : grey;
  }
  function className(level, id) {
    const c = classes[level].get(id);
    return c ? c.name : id === 0 ? "unlabelled" : "class " + id;
  }
  const palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
    "#7f7f7f", "#bcbd22", "#17becf", "#aec7e8", "#ffbb78"].map(hex);
  function hashColor(v) {
    let h = Math.imul(v ^ 0x9e3779b9, 0x85ebca6b);
    h ^= h >>> 13;
    h = Math.imul(h, 0xc2b2ae35);
    h ^= h >>> 16;
    return [64 + (h & 0xbf), 64 + ((h >>> 8) & 0xbf), 64 + ((h >>> 16) & 0xbf)];
  }
  function ramp(t) {
    // Blue → cyan → green → yellow → red.
    t = Math.min(1, Math.max(0, t));
    const stops = [[0, 0, 255], [0, 200, 255], [0, 200, 0], [255, 220, 0], [255, 0, 0]];
    const x = t * 4, k = Math.min(3, Math.floor(x)), f = x - k;
    return stops[k].map((a, j) => Math.round(a + (stops[k + 1][j] - a) * f));
  }
  function quantile(arr, q) {
    const v = Array.from(arr).filter((x) => Number.isFinite(x)).sort((a, b) => a - b);
    return v.length ? v[Math.min(v.length - 1, Math.floor(q * v.length))] : 1;
  }

  const modes = [["l1", "L1 class"], ["l2", "L2 class"], ["l3", "L3 class"], ["instance", "instance"],
    ["intensity", "intensity"], ["scan", "scan"]];
  if (dist) modes.push(["distance", "distance to model"]);
  let mode = params.get("color") || "l2";
  if (!modes.some((m) => m[0] === mode)) mode = "l2";
  const levelOf = (m) => (m === "l1" ? 1 : m === "l3" ? 3 : 2);
  let hidden = new Set((params.get("hide") || "").split(",").filter((s) => s !== "").map(Number));
  const intenLo = quantile(inten, 0.02), intenHi = Math.max(intenLo + 1, quantile(inten, 0.98));
  const distHi = dist ? Math.max(1e-4, quantile(dist, 0.95)) : 1;

  function pointColor(i) {
    switch (mode) {
      case "l1": return classColor(1, cls[3 * i]);
      case "l2": return classColor(2, cls[3 * i + 1]);
      case "l3": return classColor(3, cls[3 * i + 2]);
      case "instance": return inst[i] ? hashColor(inst[i]) : grey;
      case "intensity": { const g = Math.round(255 * Math.min(1, Math.max(0, (inten[i] - intenLo) / (intenHi - intenLo)))); return [g, g, g]; }
      case "scan": return palette[scanId[i] % palette.length];
      case "distance": return Number.isFinite(dist[i]) ? ramp(dist[i] / distHi) : grey;
    }
    return grey;
  }

  // Points.
  const geom = new THREE.BufferGeometry();
  geom.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  const colors = new Uint8Array(3 * n);
  geom.setAttribute("color", new THREE.BufferAttribute(colors, 3, true));
  const index = new Uint32Array(n);
  geom.setIndex(new THREE.BufferAttribute(index, 1));
  const size = Number(params.get("size") || 2);
  const material = new THREE.PointsMaterial({ size: size, vertexColors: true, sizeAttenuation: false });
  const points = new THREE.Points(geom, material);
  points.frustumCulled = false;
  scene.add(points);

  // The model mesh (hidden unless model=1 or its box is ticked).
  let mesh = null, mindex = null, mcolors = null;
  if (mtri > 0) {
    const mg = new THREE.BufferGeometry();
    mg.setAttribute("position", new THREE.BufferAttribute(mpos, 3));
    mcolors = new Uint8Array(mtri * 9);
    mg.setAttribute("color", new THREE.BufferAttribute(mcolors, 3, true));
    mindex = new Uint32Array(mtri * 3);
    mg.setIndex(new THREE.BufferAttribute(mindex, 1));
    mg.computeVertexNormals();
    const mm = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide,
      transparent: true, opacity: 0.55, depthWrite: false });
    mesh = new THREE.Mesh(mg, mm);
    mesh.frustumCulled = false;
    mesh.visible = params.get("model") === "1";
    scene.add(mesh);
    scene.add(new THREE.AmbientLight(0xffffff, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(0.4, -0.6, 1);
    scene.add(sun);
  }

  function toggleLevel() { return ["l1", "l2", "l3"].includes(mode) ? levelOf(mode) : 2; }
  function recolor() {
    const lv = toggleLevel();
    let k = 0;
    for (let i = 0; i < n; i++) {
      const c = pointColor(i);
      colors[3 * i] = c[0]; colors[3 * i + 1] = c[1]; colors[3 * i + 2] = c[2];
      if (!hidden.has(cls[3 * i + lv - 1])) index[k++] = i;
    }
    geom.attributes.color.needsUpdate = true;
    geom.index.needsUpdate = true;
    geom.setDrawRange(0, k);
    if (mesh) {
      const ml = ["l1", "l2", "l3"].includes(mode) ? levelOf(mode) : 2;
      let q = 0;
      for (let t = 0; t < mtri; t++) {
        const c = classColor(ml, mcls[3 * t + ml - 1]);
        for (let v = 0; v < 3; v++) mcolors.set(c, 9 * t + 3 * v);
        if (!hidden.has(mcls[3 * t + lv - 1])) { mindex[q++] = 3 * t; mindex[q++] = 3 * t + 1; mindex[q++] = 3 * t + 2; }
      }
      mesh.geometry.attributes.color.needsUpdate = true;
      mesh.geometry.index.needsUpdate = true;
      mesh.geometry.setDrawRange(0, q);
    }
    legend();
    return k;
  }

  // Legend: the classes present at the toggle level (with counts and visibility boxes); a
  // ramp for continuous modes.
  function legend() {
    const lv = toggleLevel();
    const counts = new Map();
    for (let i = 0; i < n; i++) { const c = cls[3 * i + lv - 1]; counts.set(c, (counts.get(c) || 0) + 1); }
    document.getElementById("legend-title").textContent =
      ["l1", "l2", "l3"].includes(mode) ? "L" + lv + " classes" : modes.find((m) => m[0] === mode)[1] + " · L2 classes";
    const r = document.getElementById("ramp");
    if (mode === "distance") {
      r.style.background = "linear-gradient(to right," + [0, 0.25, 0.5, 0.75, 1].map((t) => "rgb(" + ramp(t) + ")").join(",") + ")";
      r.title = "0 … " + (distHi * 1000).toFixed(1) + " mm";
      r.style.display = "block";
    } else r.style.display = "none";
    const ul = document.getElementById("legend-list");
    ul.textContent = "";
    for (const id of Array.from(counts.keys()).sort((a, b) => a - b)) {
      const li = document.createElement("li");
      li.dataset.class = id;
      li.dataset.level = lv;
      const box = document.createElement("input");
      box.type = "checkbox";
      box.checked = !hidden.has(id);
      box.onchange = () => { if (box.checked) hidden.delete(id); else hidden.add(id); update(); };
      const sw = document.createElement("span");
      sw.className = "swatch";
      sw.style.background = "rgb(" + classColor(lv, id) + ")";
      if (hidden.has(id)) sw.style.opacity = "0.3";
      const name = document.createElement("span");
      name.className = "name";
      name.textContent = className(lv, id);
      const count = document.createElement("span");
      count.className = "muted";
      count.textContent = " " + counts.get(id).toLocaleString("en");
      li.append(box, sw, name, count);
      ul.appendChild(li);
    }
  }

  // Camera: the view parameter, else a bird's-eye three-quarter view of the bounding box.
  const b = meta.bounds;
  const lo = new THREE.Vector3(b.min[0] - origin[0], b.min[1] - origin[1], b.min[2] - origin[2]);
  const hi = new THREE.Vector3(b.max[0] - origin[0], b.max[1] - origin[1], b.max[2] - origin[2]);
  const centre = lo.clone().add(hi).multiplyScalar(0.5);
  const diag = Math.max(1, lo.distanceTo(hi));
  const view = (params.get("view") || "").split(",").map(Number);
  if (view.length === 6 && view.every(Number.isFinite)) {
    camera.position.set(view[0] - origin[0], view[1] - origin[1], view[2] - origin[2]);
    controls.target.set(view[3] - origin[0], view[4] - origin[1], view[5] - origin[2]);
  } else {
    camera.position.copy(centre).add(new THREE.Vector3(-0.55, -0.75, 0.6).multiplyScalar(diag));
    controls.target.copy(centre);
  }
  camera.near = diag * 1e-4;
  camera.far = diag * 20;
  camera.updateProjectionMatrix();
  controls.update();

  // Clipping box: six planes from min/max sliders per axis (world coordinates).
  const planes = [0, 1, 2].flatMap((a) => {
    const nrm = [0, 0, 0]; nrm[a] = 1;
    const neg = [0, 0, 0]; neg[a] = -1;
    return [new THREE.Plane(new THREE.Vector3(...nrm), -lo.getComponent(a)),
      new THREE.Plane(new THREE.Vector3(...neg), hi.getComponent(a))];
  });
  const clipUi = document.getElementById("clipbox");
  const sliders = [];
  ["x", "y", "z"].forEach((ax, a) => {
    for (const side of [0, 1]) {
      const lab = document.createElement("label");
      lab.textContent = ax + (side ? " max " : " min ");
      const s = document.createElement("input");
      s.type = "range";
      s.min = lo.getComponent(a); s.max = hi.getComponent(a);
      s.step = (hi.getComponent(a) - lo.getComponent(a)) / 500 || 0.01;
      s.value = side ? s.max : s.min;
      s.oninput = () => setClip();
      lab.appendChild(s);
      clipUi.appendChild(lab);
      sliders.push(s);
    }
  });
  function setClip() {
    for (let a = 0; a < 3; a++) {
      planes[2 * a].constant = -Number(sliders[2 * a].value);
      planes[2 * a + 1].constant = Number(sliders[2 * a + 1].value);
    }
    render();
  }
  const clipBox = document.getElementById("clip");
  function applyClip(on) {
    material.clippingPlanes = on ? planes : [];
    if (mesh) mesh.material.clippingPlanes = on ? planes : [];
    clipUi.style.display = on ? "block" : "none";
    material.needsUpdate = true;
    if (mesh) mesh.material.needsUpdate = true;
    setClip();
  }
  clipBox.onchange = () => applyClip(clipBox.checked);
  const clip = (params.get("clip") || "").split(",").map(Number);
  if (clip.length === 6 && clip.every(Number.isFinite)) {
    for (let a = 0; a < 3; a++) {
      sliders[2 * a].value = clip[a] - origin[a];
      sliders[2 * a + 1].value = clip[3 + a] - origin[a];
    }
    clipBox.checked = true;
  }
  function clipped(i) {
    if (!clipBox.checked) return false;
    for (let a = 0; a < 3; a++) {
      const v = pos[3 * i + a];
      if (v < Number(sliders[2 * a].value) || v > Number(sliders[2 * a + 1].value)) return true;
    }
    return false;
  }

  // Picking: the visible point nearest the camera within 6 px of the click.
  function pick(ev) {
    const rect = renderer.domElement.getBoundingClientRect();
    pickAt(ev.clientX - rect.left, ev.clientY - rect.top);
  }
  function pickAt(mx, my) {
    const rect = renderer.domElement.getBoundingClientRect();
    const m = new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).elements;
    const w = rect.width, h = rect.height, count = geom.drawRange.count;
    let best = -1, bestZ = Infinity;
    for (let k = 0; k < count; k++) {
      const i = index[k];
      const x = pos[3 * i], y = pos[3 * i + 1], z = pos[3 * i + 2];
      const cw = m[3] * x + m[7] * y + m[11] * z + m[15];
      if (cw <= 0) continue;
      const sx = ((m[0] * x + m[4] * y + m[8] * z + m[12]) / cw * 0.5 + 0.5) * w;
      const sy = (0.5 - (m[1] * x + m[5] * y + m[9] * z + m[13]) / cw * 0.5) * h;
      if (Math.abs(sx - mx) > 6 || Math.abs(sy - my) > 6 || cw >= bestZ || clipped(i)) continue;
      best = i; bestZ = cw;
    }
    showPick(best);
  }
  function showPick(i) {
    const box = document.getElementById("pick");
    if (i < 0) { box.style.display = "none"; return; }
    const e = instances.get(inst[i]);
    const rows = [
      ["L1 / L2 / L3", [1, 2, 3].map((l) => className(l, cls[3 * i + l - 1])).join(" / ")],
      ["instance", inst[i] ? inst[i] + (e ? " · " + e.name : "") : "none"],
      ["IFC class", e ? e.ifc_class : ""],
      ["GlobalId", e ? e.guid : ""],
      ["scan", (meta.scans[scanId[i]] || "") + " (" + scanId[i] + ")"],
      ["range", range[i].toFixed(3) + " m"],
      ["intensity", String(inten[i])],
      ["position", [0, 1, 2].map((a) => (pos[3 * i + a] + origin[a]).toFixed(3)).join(", ")],
    ];
    if (dist) rows.push(["distance to model", Number.isFinite(dist[i]) ? (dist[i] * 1000).toFixed(2) + " mm" : "none within reach"]);
    box.textContent = "";
    const t = document.createElement("table");
    for (const [k, v] of rows) {
      const tr = t.insertRow();
      tr.insertCell().textContent = k;
      tr.insertCell().textContent = v;
    }
    box.appendChild(t);
    box.style.display = "block";
    box.dataset.point = i;
    document.body.dataset.picked = e ? e.guid : "";
  }
  let down = null;
  renderer.domElement.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY]; });
  renderer.domElement.addEventListener("pointerup", (e) => {
    if (down && Math.abs(e.clientX - down[0]) + Math.abs(e.clientY - down[1]) < 4) pick(e);
    down = null;
  });

  // Controls.
  const sel = document.getElementById("color");
  for (const [v, label] of modes) sel.add(new Option(label, v, false, v === mode));
  sel.onchange = () => { mode = sel.value; hidden = new Set(); update(); };
  const sizeIn = document.getElementById("size");
  sizeIn.value = size;
  document.getElementById("size-v").textContent = size + " px";
  sizeIn.oninput = () => {
    material.size = Number(sizeIn.value);
    document.getElementById("size-v").textContent = sizeIn.value + " px";
    render();
  };
  const modelBox = document.getElementById("model");
  if (mesh) {
    modelBox.checked = mesh.visible;
    document.getElementById("model-n").textContent = mtri.toLocaleString("en") + " triangles";
    modelBox.onchange = () => { mesh.visible = modelBox.checked; render(); };
  } else document.getElementById("model-row").style.display = "none";

  function update() {
    const k = recolor();
    document.getElementById("count").textContent = n.toLocaleString("en") + " points shown of " +
      meta.total_points.toLocaleString("en") + (k < n ? " (" + k.toLocaleString("en") + " visible)" : "") +
      (n < meta.total_points ? ", decimated (seed " + meta.seed + ")" : "");
    document.body.dataset.visible = k;
    render();
  }
  function render() { renderer.render(scene, camera); }
  controls.addEventListener("change", render);
  window.addEventListener("resize", () => {
    camera.aspect = host.clientWidth / host.clientHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(host.clientWidth, host.clientHeight);
    render();
  });

  if (params.get("ui") === "0") for (const el of document.querySelectorAll(".box")) el.style.visibility = "hidden";
  applyClip(clipBox.checked);
  update();
  document.body.dataset.points = n;
  document.body.dataset.mode = mode;
  const at = (params.get("pick") || "").split(",").map(Number);
  if (at.length === 2 && at.every(Number.isFinite)) pickAt(at[0], at[1]);

  // fps=1: times 20 frames, each drawn and read back (so the GPU has finished it), and
  // records the frame rate in <body data-fps> (the timing needs real time: no virtual time).
  if (params.get("fps") === "1") {
    const gl = renderer.getContext(), px = new Uint8Array(4);
    const t0 = performance.now();
    for (let f = 0; f < 20; f++) {
      camera.position.applyAxisAngle(new THREE.Vector3(0, 0, 1), 0.01);
      camera.lookAt(controls.target);
      render();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    }
    document.body.dataset.fps = (20000 / (performance.now() - t0)).toFixed(1);
  }
})();
