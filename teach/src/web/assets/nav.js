// Navigation: draw the path over the world's imagery by clicking waypoints,
// or freehand in draw mode (the server snaps the trace to S and G).
(() => {
  const SIZE = 640;
  const nav = { view: null };
  window.alfdNav = nav;
  function decode(b64) {
    const s = atob(b64), out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  function imagery(world) {
    if (world._image) return world._image;
    const rgb = decode(world.rgb), nodata = world.nodata ? decode(world.nodata) : null;
    const c = document.createElement("canvas");
    c.width = world.cols; c.height = world.rows;
    const ctx = c.getContext("2d"), img = ctx.createImageData(world.cols, world.rows);
    for (let i = 0; i < world.rows * world.cols; i++) {
      const none = nodata && nodata[i];
      img.data[4 * i] = none ? 40 : rgb[3 * i];
      img.data[4 * i + 1] = none ? 40 : rgb[3 * i + 1];
      img.data[4 * i + 2] = none ? 40 : rgb[3 * i + 2];
      img.data[4 * i + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
    world._image = c;
    return c;
  }
  alfd.show = (q, world) => {
    const { el } = alfd;
    const query = q.query;
    const waypoints = [];
    const trace = [];
    let path = null, drawing = false;
    const answer = () => (trace.length ? { trace } : { waypoints });
    const fit = Math.min(SIZE / world.cols, SIZE / world.rows);
    const view = { scale: fit, x: (SIZE - fit * world.cols) / 2, y: (SIZE - fit * world.rows) / 2 };
    const canvas = el("canvas", { id: "map", width: SIZE, height: SIZE, "aria-label": "world imagery: click to add a waypoint, drag to pan, wheel to zoom" });
    const info = el("div", { id: "pathinfo", class: "muted" });
    const submitB = el("button", { id: "submit", class: "primary", text: "Submit path", onclick: send });
    const panel = el("div", { class: "panel" }, [
      el("div", { text: "Drive from S (green) to G (red): click waypoints on the map; the path follows straight lines between them. Or switch Draw on and drag from S to G: the path follows your trace. Drag to pan (Draw off), wheel or +/− to zoom." }),
      el("div", { class: "row" }, [
        el("button", { id: "drawmode", text: "Draw: off", "aria-pressed": "false", onclick: () => {
          drawing = !drawing;
          const b = alfd.$("drawmode");
          b.textContent = drawing ? "Draw: on" : "Draw: off";
          b.setAttribute("aria-pressed", String(drawing));
          b.classList.toggle("primary", drawing);
        } }),
        el("button", { id: "undo", text: "Undo", onclick: () => { if (trace.length) trace.length = 0; else waypoints.pop(); update(); } }),
        el("button", { id: "clear", text: "Clear", onclick: () => { waypoints.length = 0; trace.length = 0; update(); } }),
        el("button", { id: "zoomin", text: "+", onclick: () => zoom(1.5, SIZE / 2, SIZE / 2) }),
        el("button", { id: "zoomout", text: "−", onclick: () => zoom(1 / 1.5, SIZE / 2, SIZE / 2) }),
        el("button", { id: "fit", text: "Fit", onclick: () => { view.scale = fit; view.x = (SIZE - fit * world.cols) / 2; view.y = (SIZE - fit * world.rows) / 2; draw(); } }),
      ]),
      el("div", { class: "row" }, [submitB]),
      info,
      el("div", { class: "muted", text: world.rows + "×" + world.cols + " cells of " + world.cell_size_m + " m; imagery: RGB composite of the feature bands (" + world.bands.slice(0, 6).join(", ") + (world.bands.length > 6 ? ", …" : "") + ")" }),
      el("div", { class: "muted", text: "start row " + query.start.row + ", col " + query.start.col + " → goal row " + query.goal.row + ", col " + query.goal.col }),
    ]);
    alfd.$("main").append(canvas, panel);
    const ctx = canvas.getContext("2d");
    const image = imagery(world);
    const toCanvas = (r, c) => [view.x + (c + 0.5) * view.scale, view.y + (r + 0.5) * view.scale];
    function draw() {
      ctx.fillStyle = "#333"; ctx.fillRect(0, 0, SIZE, SIZE);
      ctx.imageSmoothingEnabled = false;
      ctx.drawImage(image, view.x, view.y, world.cols * view.scale, world.rows * view.scale);
      if (path) {
        ctx.strokeStyle = "#ffd400"; ctx.lineWidth = Math.max(2, view.scale * 0.45); ctx.lineJoin = "round";
        ctx.beginPath();
        path.forEach(([r, c], i) => { const [x, y] = toCanvas(r, c); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
        ctx.stroke();
      }
      if (trace.length > 1) {
        ctx.strokeStyle = "rgba(255,255,255,0.8)"; ctx.lineWidth = 1.5; ctx.setLineDash([4, 3]);
        ctx.beginPath();
        trace.forEach(([r, c], i) => { const [x, y] = toCanvas(r, c); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
        ctx.stroke(); ctx.setLineDash([]);
      }
      for (const [r, c] of waypoints) {
        const [x, y] = toCanvas(r, c);
        ctx.fillStyle = "#fff"; ctx.strokeStyle = "#000"; ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.arc(x, y, 5, 0, 7); ctx.fill(); ctx.stroke();
      }
      for (const [cell, color, label] of [[query.start, "#1db32b", "S"], [query.goal, "#e0241b", "G"]]) {
        const [x, y] = toCanvas(cell.row, cell.col);
        ctx.fillStyle = color; ctx.strokeStyle = "#fff"; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.arc(x, y, 9, 0, 7); ctx.fill(); ctx.stroke();
        ctx.fillStyle = "#fff"; ctx.font = "bold 11px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
        ctx.fillText(label, x, y + 0.5);
      }
    }
    function zoom(f, cx, cy) {
      const s = Math.min(Math.max(view.scale * f, fit * 0.5), fit * 40);
      view.x = cx - (cx - view.x) * s / view.scale; view.y = cy - (cy - view.y) * s / view.scale; view.scale = s;
      draw();
    }
    async function update() {
      path = null;
      draw();
      const p = await alfd.preview(answer());
      path = p ? p.path : null;
      info.textContent = p ? "path: " + p.cells + " cells, " + (trace.length ? "drawn freehand (" + trace.length + " cells traced)" : waypoints.length + " waypoints") : "";
      draw();
    }
    async function send() {
      submitB.disabled = true;
      const ok = await alfd.submit(answer());
      if (!ok) submitB.disabled = false;
    }
    let drag = null, tracing = false;
    const cellAt = (e) => {
      const b = canvas.getBoundingClientRect();
      return [Math.floor((e.clientY - b.top - view.y) / view.scale), Math.floor((e.clientX - b.left - view.x) / view.scale)];
    };
    const inside = ([row, col]) => row >= 0 && col >= 0 && row < world.rows && col < world.cols;
    function traceAt(e) {
      const cell = cellAt(e), last = trace[trace.length - 1];
      if (inside(cell) && !(last && last[0] === cell[0] && last[1] === cell[1])) { trace.push(cell); draw(); }
    }
    canvas.addEventListener("pointerdown", (e) => {
      if (drawing) {
        tracing = true; trace.length = 0; waypoints.length = 0; path = null;
        canvas.setPointerCapture(e.pointerId);
        traceAt(e);
        return;
      }
      drag = { x: e.offsetX, y: e.offsetY, vx: view.x, vy: view.y, moved: false };
    });
    canvas.addEventListener("pointermove", (e) => {
      if (tracing) { for (const c of (e.getCoalescedEvents ? e.getCoalescedEvents() : [e])) traceAt(c); return; }
      if (!drag) return;
      const dx = e.offsetX - drag.x, dy = e.offsetY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 4) drag.moved = true;
      if (drag.moved) { view.x = drag.vx + dx; view.y = drag.vy + dy; draw(); }
    });
    canvas.addEventListener("pointerup", (e) => {
      if (tracing) { traceAt(e); tracing = false; update(); return; }
      const d = drag; drag = null;
      if (!d || d.moved) return;
      const col = Math.floor((e.offsetX - view.x) / view.scale), row = Math.floor((e.offsetY - view.y) / view.scale);
      if (row < 0 || col < 0 || row >= world.rows || col >= world.cols) return;
      trace.length = 0;
      waypoints.push([row, col]);
      update();
    });
    canvas.addEventListener("wheel", (e) => { e.preventDefault(); zoom(e.deltaY < 0 ? 1.25 : 0.8, e.offsetX, e.offsetY); }, { passive: false });
    // for tests and scripts: where a cell's centre is on the screen
    nav.cellToClient = (r, c) => { const b = canvas.getBoundingClientRect(); const [x, y] = toCanvas(r, c); return [b.left + x, b.top + y]; };
    nav.waypoints = waypoints;
    nav.trace = trace;
    nav.path = () => path;
    update();
  };
})();
