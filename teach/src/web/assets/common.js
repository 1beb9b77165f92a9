// The page's common part: token, API calls, polling for the waiting question.
const alfd = (() => {
  const token = new URLSearchParams(location.search).get("token") || "";
  const $ = (id) => document.getElementById(id);
  const state = { question: null, world: null, worldId: null, shownAt: 0, domain: null, busy: false };
  async function api(method, path, body) {
    const init = { method, headers: { "X-Alfd-Token": token } };
    if (body !== undefined) { init.body = JSON.stringify(body); init.headers["Content-Type"] = "application/json"; }
    const r = await fetch(path, init);
    let data = null;
    try { data = await r.json(); } catch (e) { data = { error: "the server sent no JSON (" + r.status + ")" }; }
    return { status: r.status, data };
  }
  function error(message) {
    const e = $("error");
    e.textContent = message || "";
    e.hidden = !message;
  }
  function status(message) { $("status").textContent = message || ""; }
  // Sends the current question's answer; resolves true when accepted.
  async function submit(answer) {
    if (!state.question || state.busy) return false;
    state.busy = true;
    const id = state.question.id;
    const t0 = performance.now();
    const r = await api("POST", "/api/answer", { id, answer });
    state.busy = false;
    window.alfdLastLatencyMs = performance.now() - t0;
    if (r.status === 200) {
      error("");
      status("Answer " + (id + 1) + " accepted (you took " + r.data.teacher_seconds.toFixed(1) + " s). Waiting for the next question…");
      state.question = null;
      $("main").innerHTML = "";
      return true;
    }
    error(r.data.error || ("the server refused the answer (" + r.status + ")"));
    return false;
  }
  async function preview(answer) {
    if (!state.question) return null;
    const r = await api("POST", "/api/preview", { id: state.question.id, answer });
    if (r.status === 200) { error(""); return r.data; }
    error(r.data.error || ("preview refused (" + r.status + ")"));
    return null;
  }
  let timer = null;
  // One loop: asks for the waiting question every 300 ms.
  async function poll() {
    try { await check(); } catch (e) {
      $("place").textContent = "the run has ended or the server is gone";
      state.question = null;
    }
    setTimeout(poll, 300);
  }
  async function check() {
    const r = await api("GET", "/api/query");
    if (r.status !== 200) { error(r.data.error); return; }
    const q = r.data;
    $("answered").textContent = q.answered + " answered";
    if (q.state !== "question") {
      $("place").textContent = "no question waiting";
      if (state.question) { state.question = null; $("main").innerHTML = ""; }
      return;
    }
    if (state.question && state.question.id === q.id) return;
    if (state.worldId !== q.world) {
      const w = await api("GET", "/api/world");
      if (w.status !== 200) return;
      state.world = w.data;
      state.worldId = q.world;
    }
    state.question = q;
    state.shownAt = performance.now();
    $("place").textContent = q.place;
    error("");
    $("main").innerHTML = "";
    alfd.show(q, state.world);
    tick();
    document.body.dataset.question = String(q.id);
  }
  function tick() {
    $("timer").textContent = state.question ? ((performance.now() - state.shownAt) / 1000).toFixed(0) + " s" : "";
  }
  function el(tag, attrs, children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "text") e.textContent = v; else if (k.startsWith("on")) e.addEventListener(k.slice(2), v); else e.setAttribute(k, v);
    }
    for (const c of children || []) e.appendChild(c);
    return e;
  }
  return {
    state, api, submit, preview, error, status, el, $,
    show: () => {},
    start() { timer = setInterval(tick, 250); poll(); },
  };
})();
