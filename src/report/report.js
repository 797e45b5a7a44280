// riskroute plan report: draws the map, the layers, the profile and the tables from the JSON
// block #report-data. No network, no libraries. DOM contract: see src/report/mod.rs.
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("report-data").textContent);
  const SVGNS = "http://www.w3.org/2000/svg";
  const G = D.grid;
  const P = G.pooling;
  const CELL = G.l_xy_m * P.pool; // metres per embedded cell
  const X = P.nx * CELL, Y = P.ny * CELL; // extent of the embedded cells
  const Q_NONE = 65535, Q_MAX = 65534;
  const OBSTACLE = [64, 64, 64];

  function el(tag, attrs, parent) {
    const e = document.createElementNS(SVGNS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function h(tag, attrs, parent, text) {
    const e = document.createElement(tag);
    for (const k in attrs || {}) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    if (parent) parent.appendChild(e);
    return e;
  }
  function bytes(b64) {
    const s = atob(b64);
    const out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  function codes(b64) {
    const b = bytes(b64);
    const q = new Uint16Array(b.length / 2);
    for (let i = 0; i < q.length; i++) q[i] = b[2 * i] | (b[2 * i + 1] << 8);
    return q;
  }
  function fmt(v) {
    if (v === null || v === undefined || !isFinite(v)) return "—";
    if (v === 0) return "0";
    const a = Math.abs(v);
    return a >= 1e5 || a < 1e-3 ? v.toExponential(3) : v.toPrecision(4);
  }
  function fixed(v, n) { return v === null || v === undefined ? "—" : v.toFixed(n); }
  const sy = (north) => Y - north; // map y in the SVG: north up
  const dm = (v) => v / 10;
  function ringPath(r) {
    let s = "";
    for (let i = 0; i + 1 < r.length; i += 2) s += (i ? "L" : "M") + dm(r[i]) + " " + sy(dm(r[i + 1]));
    return s;
  }

  // ---- layers: decode once ----
  const layers = D.layers.map((l) => ({ key: l.key, label: l.label, unit: l.unit, min: l.min, max: l.max, q: codes(l.q) }));
  const obst = bytes(D.obstacles);
  const cols = P.nx * P.ny;
  const value = (layer, idx) => {
    const q = layer.q[idx];
    return q === Q_NONE ? NaN : layer.min + (q * (layer.max - layer.min)) / Q_MAX;
  };

  // ---- state ----
  const state = { raster: "total", level: "max", show: {} };
  const TOGGLES = [
    ["obstacles", "obstacles", true], ["buildings", "buildings", true], ["roads", "roads", true],
    ["districts", "districts", true], ["nofly", "no-fly zones", true], ["amenities", "amenities", false],
    ["fence", "fence", true], ["voxelpath", "voxel path", true], ["route", "flown waypoints", true],
  ];
  TOGGLES.forEach(([k, , on]) => (state.show[k] = on));

  // ---- page text ----
  const sc = D.scenario;
  document.getElementById("subtitle").textContent =
    `scenario ${sc.name}${sc.description ? " — " + sc.description : ""} · ${sc.uav} · planner ${D.planner.name}, ${D.planner.objective} objective, ` +
    (D.planner.optimal ? "optimal (proven)" : "not proven optimal") + ` · riskroute ${D.riskroute_version}`;
  const saf = document.getElementById("safety");
  saf.className = D.safety.passed ? "pass" : "fail";
  const det = h("details", {}, saf);
  h("summary", {}, det, D.safety.passed
    ? "Safety check passed: the mission of " + D.name + ".plan was checked again when this report was built"
    : "Safety check FAILED: " + D.safety.violations.length + " violation(s) in " + D.name + ".plan");
  if (D.safety.violations.length) {
    const ul = h("ul", {}, det);
    D.safety.violations.forEach((v) => h("li", {}, ul, v));
  }
  h("div", {}, det, "Checked:");
  const ulc = h("ul", {}, det);
  D.safety.checked.forEach((v) => h("li", {}, ulc, v));
  if (D.safety.not_checked.length) {
    h("div", {}, det, "Not checked:");
    const uln = h("ul", {}, det);
    D.safety.not_checked.forEach((v) => h("li", {}, uln, v));
  }
  const sum = document.getElementById("summary");
  D.summary.forEach(([k, v]) => {
    const tr = h("tr", {}, sum);
    h("td", {}, tr, k);
    h("td", {}, tr, v);
  });

  // ---- layer switches ----
  const lay = document.getElementById("layers");
  function fieldset(title) {
    const f = h("fieldset", {}, lay);
    h("legend", {}, f, title);
    return f;
  }
  function input(parent, type, name, val, text, checked, onchange) {
    const lab = h("label", {}, parent);
    const i = h("input", { type: type, name: name, value: val }, lab);
    i.checked = checked;
    i.addEventListener("change", onchange);
    lab.appendChild(document.createTextNode(" " + text));
    return i;
  }
  const fr = fieldset("Risk layer");
  layers.forEach((l) => input(fr, "radio", "raster", l.key, l.label, l.key === state.raster, () => { state.raster = l.key; redrawRaster(); }));
  input(fr, "radio", "raster", "none", "none", false, () => { state.raster = "none"; redrawRaster(); });
  const fl = fieldset("Altitude");
  input(fl, "radio", "level", "max", "max over layers", true, () => { state.level = "max"; redrawRaster(); });
  G.layer_altitudes_m.forEach((a, k) => input(fl, "radio", "level", String(k), `k=${k} (${a} m)`, false, () => { state.level = k; redrawRaster(); }));
  const fo = fieldset("Overlays");
  TOGGLES.forEach(([k, text]) => input(fo, "checkbox", k, k, text, state.show[k], (e) => { state.show[k] = e.target.checked; applyToggles(); }));

  // ---- map ----
  const mapDiv = document.getElementById("map");
  const svg = el("svg", { class: "map", preserveAspectRatio: "xMidYMid meet" }, mapDiv);
  const rasterImg = el("image", { x: 0, y: 0, width: X, height: Y, preserveAspectRatio: "none", style: "image-rendering: pixelated" }, svg);
  const groups = {};
  ["districts", "roads", "buildings", "nofly", "amenities", "fence", "voxelpath", "route", "marks"].forEach((k) => (groups[k] = el("g", { id: "g-" + k }, svg)));
  el("rect", { x: 0, y: 0, width: G.x_m, height: G.y_m, fill: "none", stroke: "#333", "stroke-width": 1, "vector-effect": "non-scaling-stroke" }, svg);
  const hoverCell = el("rect", { fill: "none", stroke: "#ff00ff", "stroke-width": 2, "vector-effect": "non-scaling-stroke", visibility: "hidden", "pointer-events": "none" }, svg);
  const cursor = el("circle", { r: 1, fill: "#ff00ff", stroke: "#fff", "stroke-width": 2, "vector-effect": "non-scaling-stroke", visibility: "hidden", "pointer-events": "none" }, svg);
  const stroke = (c, w, extra) => Object.assign({ fill: "none", stroke: c, "stroke-width": w, "vector-effect": "non-scaling-stroke" }, extra || {});
  const B = D.basemap;
  B.districts.forEach((d) => d.rings.forEach((r) => {
    el("path", Object.assign({ d: ringPath(r) + "Z" }, stroke("#5b3fa0", 1.5, { "stroke-dasharray": "6 4" })), groups.districts);
    let cx = 0, cy = 0, n = 0;
    for (let i = 0; i + 1 < r.length; i += 2) { cx += dm(r[i]); cy += dm(r[i + 1]); n++; }
    const t = el("text", { x: cx / n, y: sy(cy / n), "text-anchor": "middle", fill: "#5b3fa0", class: "district-label" }, groups.districts);
    t.textContent = d.name;
  }));
  B.roads.forEach((r) => el("path", Object.assign({ d: ringPath(r) }, stroke("#8a8f99", 2)), groups.roads));
  let bpath = "";
  B.buildings.forEach((b) => (bpath += ringPath(b.r) + "Z"));
  el("path", { d: bpath, fill: "rgba(255,255,255,0.25)", stroke: "#111", "stroke-width": 0.8, "vector-effect": "non-scaling-stroke" }, groups.buildings);
  B.no_fly.forEach((z) => z.rings.forEach((r) => el("path", Object.assign({ d: ringPath(r) + "Z" }, stroke("#e61414", 3, { fill: "rgba(230,20,20,0.15)" })), groups.nofly)));
  B.amenities.forEach((a) => el("circle", { cx: dm(a[0]), cy: sy(dm(a[1])), r: 1, class: "amenity", fill: "#ff7f0e", stroke: "#000", "stroke-width": 0.5, "vector-effect": "non-scaling-stroke" }, groups.amenities));
  D.fence.forEach((f) => el("path", Object.assign({ d: ringPath(f.r) + "Z" }, f.inclusion
    ? stroke("#18a058", 2.5, { "stroke-dasharray": "10 5" })
    : stroke("#b3261e", 2.5, { fill: "rgba(179,38,30,0.25)", "stroke-dasharray": "4 3" })), groups.fence));
  const vc = (v) => [(v[0] + 0.5) * G.l_xy_m, sy((v[1] + 0.5) * G.l_xy_m)];
  if (D.voxel_path.length) {
    const d = D.voxel_path.map((v, n) => (n ? "L" : "M") + vc(v).join(" ")).join("");
    el("path", Object.assign({ d: d }, stroke("#000", 5)), groups.voxelpath);
    el("path", Object.assign({ d: d }, stroke("#ffffff", 3)), groups.voxelpath);
  }
  const items = D.flight.items;
  const pos = items.filter((i) => i.has_position);
  if (pos.length) {
    const d = pos.map((i, n) => (n ? "L" : "M") + i.x_m + " " + sy(i.y_m)).join("");
    el("path", Object.assign({ d: d }, stroke("#000", 5)), groups.route);
    el("path", Object.assign({ d: d }, stroke("#ff8c00", 3)), groups.route);
  }
  const marks = pos.map((it) => {
    const cls = "waypoint" + (it.command === 22 ? " takeoff" : it.command === 21 ? " land" : "");
    const c = el("circle", { cx: it.x_m, cy: sy(it.y_m), r: 1, class: cls, "data-seq": it.seq, "stroke-width": 1.5, "vector-effect": "non-scaling-stroke" }, groups.marks);
    c.addEventListener("mouseenter", (e) => { e.stopPropagation(); focusItem(it.seq, false); });
    c.addEventListener("mouseleave", () => unfocus());
    c.addEventListener("click", (e) => { e.stopPropagation(); focusItem(it.seq, true); });
    return c;
  });
  // The takeoff is under the first waypoint: draw it larger, beneath.
  marks.forEach((m) => { if (m.classList.contains("takeoff")) groups.marks.insertBefore(m, groups.marks.firstChild); });

  // ---- view box: zoom and pan ----
  // The whole grid with a margin, so markers on its edge are drawn whole.
  const PAD = 0.03 * Math.max(X, Y);
  const HOME = { x: -PAD, y: -PAD, w: X + 2 * PAD, h: Y + 2 * PAD };
  let vb = Object.assign({}, HOME);
  function metresPerPixel() {
    const r = svg.getBoundingClientRect();
    return Math.max(vb.w / Math.max(r.width, 1), vb.h / Math.max(r.height, 1));
  }
  function applyView() {
    svg.setAttribute("viewBox", `${vb.x} ${vb.y} ${vb.w} ${vb.h}`);
    const mpp = metresPerPixel();
    marks.forEach((m) => m.setAttribute("r", (m.classList.contains("takeoff") ? 8 : 5) * mpp));
    svg.querySelectorAll("circle.amenity").forEach((c) => c.setAttribute("r", 3 * mpp));
    cursor.setAttribute("r", 6 * mpp);
    svg.querySelectorAll("text.district-label").forEach((t) => t.setAttribute("font-size", 13 * mpp));
    drawScale(mpp);
  }
  function svgPoint(evt) {
    const p = svg.createSVGPoint();
    p.x = evt.clientX; p.y = evt.clientY;
    return p.matrixTransform(svg.getScreenCTM().inverse());
  }
  svg.addEventListener("wheel", (e) => {
    e.preventDefault();
    const p = svgPoint(e);
    const f = e.deltaY < 0 ? 1 / 1.25 : 1.25;
    const w = Math.min(Math.max(vb.w * f, CELL), X * 4);
    const k = w / vb.w;
    vb = { x: p.x - (p.x - vb.x) * k, y: p.y - (p.y - vb.y) * k, w: w, h: vb.h * k };
    applyView();
  }, { passive: false });
  let drag = null;
  svg.addEventListener("mousedown", (e) => { drag = { x: e.clientX, y: e.clientY, vb: Object.assign({}, vb) }; });
  window.addEventListener("mouseup", () => (drag = null));
  svg.addEventListener("dblclick", () => { vb = Object.assign({}, HOME); applyView(); });

  // Scale bar and north arrow (screen space, in an overlay).
  const over = el("svg", { class: "overlay", width: 200, height: 60, style: "left:10px;bottom:10px" }, mapDiv);
  over.classList.add("overlay");
  const north = el("svg", { class: "overlay", width: 40, height: 56, style: "left:10px;top:10px" }, mapDiv);
  el("path", { d: "M20 4 L30 34 L20 28 L10 34 Z", fill: "#111", stroke: "#fff", "stroke-width": 1.5 }, north);
  const nt = el("text", { x: 20, y: 52, "text-anchor": "middle", "font-size": 14, "font-weight": 700, fill: "#111", stroke: "#fff", "stroke-width": 3, "paint-order": "stroke" }, north);
  nt.textContent = "N";
  function drawScale(mpp) {
    while (over.firstChild) over.removeChild(over.firstChild);
    const target = 150 * mpp;
    const p10 = Math.pow(10, Math.floor(Math.log10(target)));
    const len = [5, 2, 1].map((m) => m * p10).find((v) => v <= target) || p10;
    const px = len / mpp;
    el("rect", { x: 0, y: 26, width: px + 20, height: 30, fill: "rgba(255,255,255,0.8)", rx: 3 }, over);
    el("path", { d: `M10 36 V46 H${10 + px} V36`, fill: "none", stroke: "#111", "stroke-width": 2 }, over);
    const t = el("text", { x: 10 + px / 2, y: 40, "text-anchor": "middle", "font-size": 12, fill: "#111" }, over);
    t.textContent = len >= 1000 ? len / 1000 + " km" : len + " m";
    t.setAttribute("class", "scale-label");
  }

  // ---- raster ----
  let rasterVersion = 0;
  const canvas = document.createElement("canvas");
  canvas.width = P.nx; canvas.height = P.ny;
  function cellAt(idx2d) {
    // (layer index k, code) of the shown level at column idx2d; k = argmax for "max".
    const L = layers.find((l) => l.key === state.raster);
    if (state.level !== "max") {
      const i = state.level * cols + idx2d;
      return { k: state.level, q: L ? L.q[i] : Q_NONE, o: obst[i] === 1 };
    }
    let best = { k: 0, q: Q_NONE, o: true };
    const ref = L || layers[0];
    for (let k = 0; k < P.nz; k++) {
      const i = k * cols + idx2d;
      if (obst[i] === 1) continue;
      const q = ref.q[i];
      if (best.o || (q !== Q_NONE && (best.q === Q_NONE || q > best.q))) best = { k: k, q: L ? q : Q_NONE, o: false };
    }
    return best;
  }
  function redrawRaster() {
    const ctx = canvas.getContext("2d");
    const img = ctx.createImageData(P.nx, P.ny);
    const lut = D.colour_scale;
    for (let j = 0; j < P.ny; j++) {
      for (let i = 0; i < P.nx; i++) {
        const c = cellAt(j * P.nx + i);
        const o = ((P.ny - 1 - j) * P.nx + i) * 4;
        let rgb = null;
        if (c.o && state.show.obstacles) rgb = OBSTACLE;
        else if (c.q !== Q_NONE) rgb = lut[Math.round((c.q / Q_MAX) * 255)];
        if (rgb) { img.data[o] = rgb[0]; img.data[o + 1] = rgb[1]; img.data[o + 2] = rgb[2]; img.data[o + 3] = 255; }
      }
    }
    ctx.putImageData(img, 0, 0);
    const v = ++rasterVersion;
    rasterImg.addEventListener("load", function done() {
      rasterImg.removeEventListener("load", done);
      if (v === rasterVersion) document.body.dataset.raster = String(v);
    });
    rasterImg.setAttribute("href", canvas.toDataURL("image/png"));
    drawLegend();
  }
  function applyToggles() {
    for (const k in groups) if (k !== "marks") groups[k].setAttribute("visibility", state.show[k] === false ? "hidden" : "visible");
    groups.marks.setAttribute("visibility", state.show.route ? "visible" : "hidden");
    redrawRaster();
  }

  // ---- legend ----
  const legend = document.getElementById("legend");
  function swatch(parent, text, draw) {
    const s = h("span", { class: "sw" }, parent);
    const g = el("svg", { viewBox: "0 0 24 14" }, s);
    draw(g);
    s.appendChild(document.createTextNode(text));
  }
  function drawLegend() {
    legend.textContent = "";
    const L = layers.find((l) => l.key === state.raster);
    if (L) {
      const bar = h("span", { class: "bar" }, legend);
      h("span", {}, bar, fmt(L.min));
      const c = h("canvas", { width: 256, height: 1 }, bar);
      const ctx = c.getContext("2d");
      const im = ctx.createImageData(256, 1);
      D.colour_scale.forEach((rgb, n) => { im.data.set([rgb[0], rgb[1], rgb[2], 255], n * 4); });
      ctx.putImageData(im, 0, 0);
      h("span", {}, bar, fmt(L.max));
      h("span", {}, bar, `${L.label}: ${L.unit}` + (state.level === "max" ? ", max over layers" : `, layer k=${state.level} (${G.layer_altitudes_m[state.level]} m above ground)`) +
        (P.pool > 1 ? `; cells of ${P.pool}×${P.pool} columns (block maximum)` : "") + "; one colour scale over all layers");
    }
    swatch(legend, "obstacle", (g) => el("rect", { x: 2, y: 2, width: 20, height: 10, fill: "rgb(64,64,64)" }, g));
    swatch(legend, "building", (g) => el("rect", { x: 2, y: 2, width: 20, height: 10, fill: "none", stroke: "#111" }, g));
    swatch(legend, "road", (g) => el("path", { d: "M2 7H22", stroke: "#8a8f99", "stroke-width": 2 }, g));
    swatch(legend, "district", (g) => el("rect", { x: 2, y: 2, width: 20, height: 10, fill: "none", stroke: "#5b3fa0", "stroke-dasharray": "4 2" }, g));
    swatch(legend, "no-fly zone", (g) => el("rect", { x: 2, y: 2, width: 20, height: 10, fill: "rgba(230,20,20,0.15)", stroke: "#e61414", "stroke-width": 2 }, g));
    swatch(legend, "fence (inclusion / exclusion)", (g) => { el("path", { d: "M2 4H22", stroke: "#18a058", "stroke-width": 2, "stroke-dasharray": "5 2" }, g); el("path", { d: "M2 10H22", stroke: "#b3261e", "stroke-width": 2, "stroke-dasharray": "3 2" }, g); });
    swatch(legend, "voxel path", (g) => { el("path", { d: "M2 7H22", stroke: "#000", "stroke-width": 5 }, g); el("path", { d: "M2 7H22", stroke: "#fff", "stroke-width": 3 }, g); });
    swatch(legend, "flown waypoints (takeoff green, land red)", (g) => { el("path", { d: "M2 7H22", stroke: "#ff8c00", "stroke-width": 3 }, g); el("circle", { cx: 12, cy: 7, r: 4, fill: "#fff", stroke: "#111" }, g); });
    const sb = h("span", { class: "sw" }, legend, "scale bar in metres; north up; wheel to zoom, drag to pan, double-click to reset");
    sb.style.color = "#5a6272";
  }

  // ---- info panel ----
  const info = document.getElementById("info");
  let pinned = null;
  function infoTable(title, rows) {
    info.textContent = "";
    h("h3", {}, info, title);
    const t = h("table", {}, info);
    rows.forEach(([k, v]) => { const tr = h("tr", {}, t); h("td", {}, tr, k); h("td", {}, tr, v); });
  }
  function itemRows(it) {
    const rows = [["command", `${it.command_name} (${it.command})`]];
    if (it.has_position) {
      rows.push(["lat / lon", `${it.lat_deg.toFixed(7)}°, ${it.lon_deg.toFixed(7)}°`]);
      rows.push(["altitude", `${it.alt_m.toFixed(1)} m (${it.frame} frame)`]);
      rows.push(["height above ground", it.agl_m === null ? "—" : `${it.agl_m.toFixed(1)} m (${it.agl_source})`]);
      rows.push(["distance from takeoff", it.distance_m === null ? "—" : `${(it.distance_m / 1000).toFixed(3)} km`]);
    } else {
      rows.push(["frame", it.frame]);
    }
    rows.push(["time from takeoff", it.time_s === null ? "—" : `${it.time_s.toFixed(0)} s (${D.flight.time_label})`]);
    const r = it.risk;
    if (r) {
      rows.push(["voxel (i, j, k)", r.voxel.join(", ")]);
      rows.push(["C_total", r.total === null ? "obstacle" : fmt(r.total)]);
      rows.push(["C_r_f", fmt(r.fatality) + " fatalities/h"]);
      rows.push(["C_r_pd / C_r_n", fmt(r.property) + " / " + fmt(r.noise)]);
      rows.push(["around (3×3×3)", `max C_total ${fmt(r.max_total_around)}, mean ${fmt(r.mean_total_around)}, ${r.obstacles_around} obstacle voxel(s)`]);
    }
    return rows;
  }
  const bySeq = {};
  items.forEach((it) => (bySeq[it.seq] = it));
  function highlight(seq) {
    document.querySelectorAll(".hl").forEach((e) => e.classList.remove("hl"));
    if (seq !== null) document.querySelectorAll(`[data-seq="${seq}"]`).forEach((e) => e.classList.add("hl"));
  }
  function focusItem(seq, pin) {
    if (pin) pinned = seq;
    highlight(seq);
    const it = bySeq[seq];
    infoTable(`Item ${seq}: ${it.command_name}`, itemRows(it));
  }
  function unfocus() {
    if (pinned !== null) focusItem(pinned, false);
    else highlight(null);
  }
  svg.addEventListener("click", () => { pinned = null; highlight(null); });
  svg.addEventListener("mousemove", (e) => {
    const p = svgPoint(e);
    if (drag) {
      const mpp = metresPerPixel();
      vb.x = drag.vb.x - (e.clientX - drag.x) * mpp;
      vb.y = drag.vb.y - (e.clientY - drag.y) * mpp;
      applyView();
      return;
    }
    if (e.target.classList && e.target.classList.contains("waypoint")) return;
    const i = Math.floor(p.x / CELL), j = Math.floor((Y - p.y) / CELL);
    if (i < 0 || j < 0 || i >= P.nx || j >= P.ny) { hoverCell.setAttribute("visibility", "hidden"); return; }
    hoverCell.setAttribute("x", i * CELL); hoverCell.setAttribute("y", Y - (j + 1) * CELL);
    hoverCell.setAttribute("width", CELL); hoverCell.setAttribute("height", CELL);
    hoverCell.setAttribute("visibility", "visible");
    if (pinned !== null) return;
    const c = cellAt(j * P.nx + i);
    const idx = c.k * cols + j * P.nx + i;
    const where = P.pool > 1 ? `columns i ${i * P.pool}–${i * P.pool + P.pool - 1}, j ${j * P.pool}–${j * P.pool + P.pool - 1}` : `i ${i}, j ${j}`;
    const rows = [["voxel", `${where}, k ${c.k} (${G.layer_altitudes_m[c.k]} m above ground)` + (state.level === "max" ? ", the layer of the largest value" : "")]];
    if (obst[idx] === 1) rows.push(["obstacle", "yes (building or no-fly zone)"]);
    layers.forEach((l) => rows.push([l.label, `${fmt(value(l, idx))} (${l.unit})`]));
    infoTable("Voxel under the pointer", rows);
  });
  svg.addEventListener("mouseleave", () => hoverCell.setAttribute("visibility", "hidden"));

  // ---- profile ----
  const prof = D.flight.profile;
  const pdiv = document.getElementById("profile");
  const PW = 1000, PH = 260, ML = 56, MR = 14, MT = 14, MB = 36;
  const ps = el("svg", { viewBox: `0 0 ${PW} ${PH}`, preserveAspectRatio: "none" }, pdiv);
  const dmax = Math.max(1, ...prof.map((p) => p[0]));
  const hmax = Math.max(G.ceiling_m, ...prof.map((p) => p[1]), ...D.flight.buildings.map((b) => b[2])) * 1.15;
  const px = (d) => ML + (d / dmax) * (PW - ML - MR);
  const py = (v) => PH - MB - (v / hmax) * (PH - MT - MB);
  function ticks(max, n) {
    const raw = max / n, p = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
    const out = [];
    for (let v = 0; v <= max + 1e-9; v += step) out.push(v);
    return out;
  }
  ticks(hmax, 5).forEach((v) => {
    el("path", { d: `M${ML} ${py(v)}H${PW - MR}`, stroke: "#e3e5e9", "stroke-width": 1 }, ps);
    const t = el("text", { x: ML - 6, y: py(v) + 4, "text-anchor": "end", "font-size": 11, fill: "#444" }, ps);
    t.textContent = v;
  });
  ticks(dmax, 8).forEach((v) => {
    const t = el("text", { x: px(v), y: PH - MB + 15, "text-anchor": "middle", "font-size": 11, fill: "#444" }, ps);
    t.textContent = dmax >= 5000 ? (v / 1000).toFixed(1) : v;
  });
  const xl = el("text", { x: (ML + PW - MR) / 2, y: PH - 4, "text-anchor": "middle", "font-size": 12, fill: "#222" }, ps);
  xl.textContent = dmax >= 5000 ? "distance from takeoff along the flight (km)" : "distance from takeoff along the flight (m)";
  const yl = el("text", { x: 12, y: (MT + PH - MB) / 2, "text-anchor": "middle", "font-size": 12, fill: "#222", transform: `rotate(-90 12 ${(MT + PH - MB) / 2})` }, ps);
  yl.textContent = "height above ground (m)";
  D.flight.buildings.forEach((b) => el("rect", { x: px(b[0]), y: py(b[2]), width: Math.max(0.5, px(b[1]) - px(b[0])), height: py(0) - py(b[2]), fill: "#969696", class: "building-bar" }, ps));
  el("path", { d: `M${ML} ${py(G.ceiling_m)}H${PW - MR}`, stroke: "#e61414", "stroke-width": 2, "stroke-dasharray": "8 6" }, ps);
  const cl = el("text", { x: PW - MR - 4, y: py(G.ceiling_m) - 5, "text-anchor": "end", "font-size": 12, fill: "#e61414" }, ps);
  cl.textContent = `ceiling ${G.ceiling_m} m above ground`;
  el("path", { d: `M${ML} ${py(0)}H${PW - MR}M${ML} ${MT}V${py(0)}`, stroke: "#333", "stroke-width": 1, fill: "none" }, ps);
  el("path", { d: prof.map((p, n) => (n ? "L" : "M") + px(p[0]) + " " + py(p[1])).join(""), stroke: "#145ac8", "stroke-width": 2.5, fill: "none" }, ps);
  const pcur = el("path", { d: "", stroke: "#ff00ff", "stroke-width": 1, visibility: "hidden" }, ps);
  pos.forEach((it) => {
    if (it.distance_m === null || it.agl_m === null) return;
    const c = el("circle", { cx: px(it.distance_m), cy: py(it.agl_m), r: 4, class: "profile-point", "data-seq": it.seq }, ps);
    c.addEventListener("mouseenter", (e) => { e.stopPropagation(); focusItem(it.seq, false); });
    c.addEventListener("mouseleave", () => unfocus());
    c.addEventListener("click", () => focusItem(it.seq, true));
  });
  function alongFlight(d) {
    // Local metres of the point `d` metres from takeoff along the legs.
    const ps2 = pos.filter((i) => i.distance_m !== null);
    for (let n = 1; n < ps2.length; n++) {
      const a = ps2[n - 1], b = ps2[n];
      if (d <= b.distance_m || n === ps2.length - 1) {
        const t = b.distance_m > a.distance_m ? Math.min(1, Math.max(0, (d - a.distance_m) / (b.distance_m - a.distance_m))) : 0;
        return [a.x_m + (b.x_m - a.x_m) * t, a.y_m + (b.y_m - a.y_m) * t];
      }
    }
    return ps2.length ? [ps2[0].x_m, ps2[0].y_m] : null;
  }
  ps.addEventListener("mousemove", (e) => {
    const r = ps.getBoundingClientRect();
    const x = ((e.clientX - r.left) / r.width) * PW;
    const d = Math.min(dmax, Math.max(0, ((x - ML) / (PW - ML - MR)) * dmax));
    pcur.setAttribute("d", `M${px(d)} ${MT}V${py(0)}`);
    pcur.setAttribute("visibility", "visible");
    const at = alongFlight(d);
    if (at) {
      cursor.setAttribute("cx", at[0]); cursor.setAttribute("cy", sy(at[1]));
      cursor.setAttribute("visibility", "visible");
    }
  });
  ps.addEventListener("mouseleave", () => { pcur.setAttribute("visibility", "hidden"); cursor.setAttribute("visibility", "hidden"); });

  // ---- items table ----
  const tbl = document.getElementById("items");
  const head = h("tr", {}, tbl);
  ["#", "command", "lat", "lon", "altitude (frame)", "above ground", "distance", "time", "C_total", "max C_total around"].forEach((t, n) => h("th", n === 1 ? { class: "l" } : {}, head, t));
  items.forEach((it) => {
    const tr = h("tr", { class: "item-row", "data-seq": it.seq }, tbl);
    const cells = [String(it.seq), it.command_name,
      it.has_position ? it.lat_deg.toFixed(7) : "—", it.has_position ? it.lon_deg.toFixed(7) : "—",
      it.has_position ? `${it.alt_m.toFixed(1)} m (${it.frame})` : it.frame,
      it.agl_m === null ? "—" : it.agl_m.toFixed(1) + " m",
      it.distance_m === null ? "—" : (it.distance_m / 1000).toFixed(3) + " km",
      it.time_s === null ? "—" : it.time_s.toFixed(0) + " s",
      it.risk ? (it.risk.total === null ? "obstacle" : fmt(it.risk.total)) : "—",
      it.risk ? fmt(it.risk.max_total_around) : "—"];
    cells.forEach((c, n) => h("td", n === 1 ? { class: "l" } : {}, tr, c));
    tr.addEventListener("mouseenter", () => focusItem(it.seq, false));
    tr.addEventListener("mouseleave", () => unfocus());
  });
  const note = h("tr", {}, tbl);
  h("td", { colspan: 10, class: "l" }, note, `Times: ${D.flight.time_note}. Items are numbered from 1 as in QGroundControl (ArduPilot's home is item 0).`);

  applyToggles();
  applyView();
  window.addEventListener("resize", applyView);
  document.body.dataset.ready = "1";
})();
