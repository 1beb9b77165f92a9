// Skills: judge a segment of the executed motion, or upload a demonstration.
(() => {
  const W = 720, H = 360;
  const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"];
  const skill = {};
  window.alfdSkill = skill;
  // Joint curves of `tr` over [0, motion_s] with the segment's bounds and a cursor at sample `k`.
  function curves(canvas, tr, segment, motion_s, k) {
    const ctx = canvas.getContext("2d"), d = tr.names.length, n = tr.t.length;
    const L = 50, R = 12, T = 14, B = 30;
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, W, H);
    let lo = Infinity, hi = -Infinity;
    for (const v of tr.data) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    if (!(hi > lo)) { lo -= 1; hi += 1; }
    const pad = (hi - lo) * 0.08; lo -= pad; hi += pad;
    const t1 = Math.max(motion_s, segment.end_s, tr.t[n - 1] || 0);
    const X = (t) => L + (W - L - R) * t / t1, Y = (v) => T + (H - T - B) * (hi - v) / (hi - lo);
    ctx.fillStyle = "#eef4ff"; ctx.fillRect(X(segment.start_s), T, X(segment.end_s) - X(segment.start_s), H - T - B);
    ctx.strokeStyle = "#999"; ctx.lineWidth = 1; ctx.strokeRect(L, T, W - L - R, H - T - B);
    ctx.fillStyle = "#444"; ctx.font = "11px sans-serif"; ctx.textAlign = "center";
    for (let i = 0; i <= 5; i++) { const t = t1 * i / 5; ctx.fillText(t.toFixed(1) + " s", X(t), H - 12); }
    ctx.textAlign = "right";
    const digits = Math.max(0, 2 - Math.floor(Math.log10(hi - lo)));
    for (let i = 0; i <= 4; i++) { const v = lo + (hi - lo) * i / 4; ctx.fillText(v.toFixed(digits), L - 4, Y(v) + 4); }
    for (let j = 0; j < d; j++) {
      ctx.strokeStyle = COLORS[j % COLORS.length]; ctx.lineWidth = 2; ctx.beginPath();
      for (let i = 0; i < n; i++) { const x = X(tr.t[i]), y = Y(tr.data[i * d + j]); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); }
      ctx.stroke();
    }
    ctx.strokeStyle = "#c00"; ctx.setLineDash([5, 4]); ctx.lineWidth = 1.5;
    for (const t of [segment.start_s, segment.end_s]) { ctx.beginPath(); ctx.moveTo(X(t), T); ctx.lineTo(X(t), H - B); ctx.stroke(); }
    ctx.setLineDash([]);
    ctx.fillStyle = "#c00"; ctx.textAlign = "left";
    ctx.fillText("from " + segment.start_s.toFixed(2) + " s", X(segment.start_s) + 4, H - B - 20);
    ctx.fillText("to " + segment.end_s.toFixed(2) + " s", X(segment.end_s) + 4, H - B - 6);
    if (n && k !== null) {
      const x = X(tr.t[k]);
      ctx.strokeStyle = "#000"; ctx.lineWidth = 1; ctx.beginPath(); ctx.moveTo(x, T); ctx.lineTo(x, H - B); ctx.stroke();
    }
  }
  // A 2-D stroke (names x, y): the end-effector path on the page with the cursor.
  function stroke(canvas, tr, k) {
    const ctx = canvas.getContext("2d"), n = tr.t.length, S = canvas.width;
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, S, S);
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (let i = 0; i < n; i++) { const x = tr.data[2 * i], y = tr.data[2 * i + 1]; x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
    const span = Math.max(x1 - x0, y1 - y0) || 1, m = 16;
    const P = (i) => [m + (S - 2 * m) * (tr.data[2 * i] - x0) / span, S - m - (S - 2 * m) * (tr.data[2 * i + 1] - y0) / span];
    ctx.strokeStyle = "#1f77b4"; ctx.lineWidth = 2; ctx.beginPath();
    for (let i = 0; i < n; i++) { const [x, y] = P(i); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); }
    ctx.stroke();
    if (n) { const [x, y] = P(k); ctx.fillStyle = "#c00"; ctx.beginPath(); ctx.arc(x, y, 5, 0, 7); ctx.fill(); }
  }
  function motionView(q, tr, segment, motion_s, padded) {
    const { el } = alfd;
    const canvas = el("canvas", { id: "curves", width: W, height: H });
    const twoD = tr.names.length === 2 && tr.names[0] === "x" && tr.names[1] === "y";
    const path = twoD && !padded ? el("canvas", { id: "stroke", width: 240, height: 240 }) : null;
    const n = tr.t.length;
    const slider = el("input", { id: "play", type: "range", min: 0, max: Math.max(0, n - 1), value: 0, step: 1 });
    const readout = el("span", { id: "readout", class: "muted" });
    let k = 0, anim = null;
    const legend = el("div", { class: "legend muted" }, [document.createTextNode("dashed red: the segment's bounds (change points of the motion); shaded: the segment asked about.  ")]);
    tr.names.forEach((name, j) => { legend.append(el("span", { style: "background:" + COLORS[j % COLORS.length] }), document.createTextNode(name + "  ")); });
    function draw() {
      curves(canvas, tr, segment, motion_s, n ? k : null);
      if (path) stroke(path, tr, k);
      if (n) readout.textContent = "t = " + tr.t[k].toFixed(2) + " s: " + tr.names.map((nm, j) => nm + " " + tr.data[k * tr.names.length + j].toFixed(3)).join(", ");
    }
    slider.addEventListener("input", () => { k = Number(slider.value); draw(); });
    const playB = el("button", { id: "playbtn", text: "▶ Play", onclick: () => {
      if (anim) { clearInterval(anim); anim = null; playB.textContent = "▶ Play"; return; }
      playB.textContent = "❚❚ Pause";
      const dt = n > 1 ? (tr.t[n - 1] - tr.t[0]) / (n - 1) : 0.05;
      anim = setInterval(() => { k = (k + 1) % Math.max(n, 1); slider.value = k; draw(); }, Math.max(10, dt * 1000));
    } });
    const box = el("div", {}, [canvas, legend, el("div", { class: "row" }, [playB, slider, readout])]);
    draw();
    return path ? [box, el("div", {}, [el("div", { class: "muted", text: "end-effector path (x, y)" }), path])] : [box];
  }
  // A pad to draw a correction on (2-D writing tasks): the executed segment
  // as a guide, in task units (x right, y up, the same scale both ways).
  function pad(tr) {
    const { el } = alfd;
    const S = 360, n = tr.t.length;
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (let i = 0; i < n; i++) { const x = tr.data[2 * i], y = tr.data[2 * i + 1]; x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
    const span = Math.max(x1 - x0, y1 - y0);
    // the server accepts the guide's box widened by 2 spans (1 unit if it is a point): the pad shows ± 1.25 spans
    const half = 1.25 * (span > 0 ? span : 0.5), cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    const toPad = (x, y) => [S / 2 + (x - cx) / half * (S / 2), S / 2 - (y - cy) / half * (S / 2)];
    const fromPad = (px, py) => [cx + (px - S / 2) / (S / 2) * half, cy - (py - S / 2) / (S / 2) * half];
    const canvas = el("canvas", { id: "pad", width: S, height: S, "aria-label": "drawing pad: press, draw the stroke, release" });
    const info = el("div", { id: "strokeinfo", class: "muted" });
    const ctx = canvas.getContext("2d");
    const stroke = [];
    let resampled = null, down = null;
    function line(pts, color, width, dash) {
      if (pts.length < 2) return;
      ctx.strokeStyle = color; ctx.lineWidth = width; ctx.setLineDash(dash || []); ctx.beginPath();
      pts.forEach(([x, y], i) => { const [u, v] = toPad(x, y); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); });
      ctx.stroke(); ctx.setLineDash([]);
    }
    function draw() {
      ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, S, S);
      ctx.fillStyle = "#555"; ctx.font = "11px sans-serif"; ctx.textAlign = "left";
      ctx.fillText("x " + (cx - half).toPrecision(3) + " … " + (cx + half).toPrecision(3) + ", y " + (cy - half).toPrecision(3) + " … " + (cy + half).toPrecision(3), 6, S - 6);
      const guide = [];
      for (let i = 0; i < n; i++) guide.push([tr.data[2 * i], tr.data[2 * i + 1]]);
      line(guide, "#9bb7d9", 6);
      if (n) {
        const [u, v] = toPad(guide[0][0], guide[0][1]);
        ctx.fillStyle = "#1db32b"; ctx.beginPath(); ctx.arc(u, v, 6, 0, 7); ctx.fill();
      }
      line(stroke.map((p) => [p[1], p[2]]), "#c0392b", 2);
      if (resampled) {
        ctx.fillStyle = "#222";
        for (let i = 0; i < resampled.samples; i++) { const [u, v] = toPad(resampled.data[2 * i], resampled.data[2 * i + 1]); ctx.fillRect(u - 1, v - 1, 2, 2); }
      }
    }
    const at = (e, t0) => {
      const b = canvas.getBoundingClientRect();
      const px = Math.min(Math.max(e.clientX - b.left, 0), S), py = Math.min(Math.max(e.clientY - b.top, 0), S);
      return [(e.timeStamp - t0) / 1000, ...fromPad(px, py)];
    };
    canvas.addEventListener("pointerdown", (e) => {
      e.preventDefault();
      canvas.setPointerCapture(e.pointerId);
      stroke.length = 0; resampled = null; down = e.timeStamp;
      stroke.push(at(e, down)); info.textContent = ""; draw();
    });
    canvas.addEventListener("pointermove", (e) => {
      if (down === null) return;
      for (const c of (e.getCoalescedEvents ? e.getCoalescedEvents() : [e])) stroke.push(at(c, down));
      draw();
    });
    canvas.addEventListener("pointerup", async (e) => {
      if (down === null) return;
      stroke.push(at(e, down)); down = null; draw();
      const p = await alfd.preview({ stroke });
      resampled = p;
      if (p) info.textContent = stroke.length + " pen samples over " + (stroke[stroke.length - 1][0] - stroke[0][0]).toFixed(2) + " s → " + p.samples + " samples at " + Number(alfd.state.world.rate_hz.toPrecision(6)) + " Hz, t = " + p.t[0].toFixed(2) + "–" + p.t[p.samples - 1].toFixed(2) + " s";
      draw();
    });
    const sendB = el("button", { id: "send-stroke", class: "primary", text: "Submit stroke", onclick: async () => {
      sendB.disabled = true;
      if (!(await alfd.submit({ stroke }))) sendB.disabled = false;
    } });
    const clearB = el("button", { id: "clear-stroke", text: "Clear", onclick: () => { stroke.length = 0; resampled = null; info.textContent = ""; alfd.error(""); draw(); } });
    draw();
    // for tests and scripts: where task point (x, y) is on the screen
    skill.padToClient = (x, y) => { const b = canvas.getBoundingClientRect(); const [u, v] = toPad(x, y); return [b.left + u, b.top + v]; };
    skill.stroke = stroke;
    skill.resampled = () => resampled;
    return el("div", { class: "panel" }, [
      el("div", { text: "Or draw it: press on the green dot (where the segment starts) and draw the part again at the speed you would write it; the light blue line is the executed segment, in the same x, y units. Submit sends your pen's samples; the server resamples them at " + Number(alfd.state.world.rate_hz.toPrecision(6)) + " Hz (black dots)." }),
      canvas, info, el("div", { class: "row" }, [clearB, sendB]),
    ]);
  }
  function upload(q, what, tr, segment, motion_s) {
    const { el } = alfd;
    const area = el("textarea", { id: "csv", placeholder: "t," + alfd.state.world.names.join(",") + "\n0.00,…" });
    const file = el("input", { id: "csvfile", type: "file", accept: ".csv,text/csv,text/plain" });
    file.addEventListener("change", () => {
      const f = file.files[0];
      if (!f) return;
      const r = new FileReader();
      r.onload = () => { area.value = r.result; };
      r.readAsText(f);
    });
    const sendB = el("button", { id: "send-csv", class: "primary", text: "Submit demonstration", onclick: async () => {
      sendB.disabled = true;
      if (!(await alfd.submit({ csv: area.value }))) sendB.disabled = false;
    } });
    const panel = el("div", { class: "panel" }, [
      el("div", { text: what }),
      el("div", { class: "muted", text: "CSV in the recorded format: header t," + alfd.state.world.names.join(",") + ", one row per sample (time in s, strictly increasing)." }),
      file, area, el("div", { class: "row" }, [sendB]),
    ]);
    const names = alfd.state.world.names;
    // a 2-D writing task: the pad (with the segment as its guide) replaces the small path view
    const drawn = tr && names.length === 2 && names[0] === "x" && names[1] === "y" ? [pad(tr)] : [];
    const parts = tr ? motionView(q, tr, segment, motion_s, drawn.length > 0) : [];
    alfd.$("main").append(...parts, ...drawn, panel);
  }
  alfd.show = (q) => {
    const { el } = alfd;
    alfd.status("");
    const query = q.query;
    if (query.Label) {
      const l = query.Label;
      const yes = el("button", { id: "yes", class: "yes", text: "Yes, this part is right", onclick: () => answer(true) });
      const no = el("button", { id: "no", class: "no", text: "No", onclick: () => answer(false) });
      async function answer(y) { yes.disabled = no.disabled = true; if (!(await alfd.submit({ label: y }))) yes.disabled = no.disabled = false; }
      const panel = el("div", { class: "panel" }, [
        el("div", { text: "Was this part of the motion done right? Segment " + l.segment.start_s.toFixed(2) + "–" + l.segment.end_s.toFixed(2) + " s of a " + l.motion_s.toFixed(2) + " s motion (task instance " + l.instance + ")." }),
        el("div", { class: "row" }, [yes, no]),
      ]);
      alfd.$("main").append(...motionView(q, l.executed, l.segment, l.motion_s), panel);
    } else if (query.Correction) {
      const c = query.Correction;
      upload(q, "Show this part again: demonstrate segment " + c.segment.start_s.toFixed(2) + "–" + c.segment.end_s.toFixed(2) + " s, starting where the executed motion starts it. The clock of your file (or drawn stroke) is moved to start at " + c.segment.start_s.toFixed(2) + " s.", c.executed, c.segment, c.motion_s);
    } else if (query.Demonstration) {
      upload(q, "Demonstrate the whole task for instance " + query.Demonstration.instance + ".", null);
    } else {
      alfd.error("unknown question: " + JSON.stringify(query).slice(0, 200));
    }
  };
})();
