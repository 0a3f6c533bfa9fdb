// aptk annotate: the page. Plain JS, no build step. Every text from the server is set with
// textContent (never as HTML), so markup in an instruction shows as text.
"use strict";

const $ = (id) => document.getElementById(id);
function h(tag, attrs, ...kids) {
  const el = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "text") el.textContent = v;
    else if (k === "style") Object.assign(el.style, v);  // CSSOM, allowed by the page's CSP (attributes are not)
    else if (k === "on") for (const [ev, fn] of Object.entries(v)) el.addEventListener(ev, fn);
    else el.setAttribute(k, v === true ? "" : v);
  }
  for (const c of kids.flat()) if (c !== null && c !== undefined) el.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return el;
}
const SVG = "http://www.w3.org/2000/svg";
function s(tag, attrs) {
  const el = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs || {})) el.setAttribute(k, v);
  return el;
}

const DEFAULT_KEYS = {
  next_item: "n", submit: "s", validate: "v", undo: "u", next_phrase: "j", prev_phrase: "k",
  next_target: "]", prev_target: "[", navigate: "1", retrieve: "2", pickup: "3", edit_tree: "e",
  edit_text: "i", approve: "a", reject: "x", view_queue: "q", view_review: "r", view_corpus: "c",
  view_agreement: "g", view_retrain: "t", help: "?", hypothesize: "h",
};
const KEY_HELP = {
  next_item: "open the next queue item", submit: "submit and next", validate: "validate", undo: "undo the last edit",
  next_phrase: "next phrase", prev_phrase: "previous phrase", next_target: "next object as target",
  prev_target: "previous object as target", navigate: "behavior: navigate", retrieve: "behavior: retrieve",
  pickup: "behavior: pickup", edit_tree: "edit the tree", edit_text: "edit the text", approve: "approve (review)",
  reject: "reject (review)", view_queue: "queue", view_review: "review", view_corpus: "corpus",
  view_agreement: "agreement", view_retrain: "retrain", help: "this help",
  hypothesize: "mark the target hypothesized (not seen) or seen again; shift-click on the map does it for any object",
};

const S = {
  token: sessionStorage.getItem("aptk.token") || "", me: null, config: null, view: "queue",
  keys: Object.assign({}, DEFAULT_KEYS, JSON.parse(localStorage.getItem("aptk.keys") || "{}")),
  queue: [], ed: null, review: null, retrainTimer: null,
};

// ---- server ---------------------------------------------------------------------------------------
async function api(method, path, body) {
  const opt = { method, headers: { Authorization: "Bearer " + S.token } };
  if (body !== undefined) { opt.headers["Content-Type"] = "application/json"; opt.body = JSON.stringify(body); }
  const r = await fetch(path, opt);
  let data = null;
  try { data = await r.json(); } catch (e) { data = { error: "no JSON answer (" + r.status + ")" }; }
  return { status: r.status, ok: r.ok, data };
}
function toast(msg, bad) {
  const t = $("toast");
  t.textContent = msg;
  t.className = bad ? "bad" : "good";
  clearTimeout(toast.timer);
  toast.timer = setTimeout(() => { t.textContent = ""; t.className = ""; }, 6000);
}
function fill(sel, values, blank) {
  sel.replaceChildren(...(blank !== undefined ? [h("option", { value: "", text: blank })] : []), ...values.map((v) => h("option", { value: v, text: v })));
}

// ---- sign in and views ----------------------------------------------------------------------------
async function signIn(token) {
  S.token = token;
  const r = await api("GET", "/api/me");
  if (!r.ok) { toast(r.data.error, true); S.token = ""; sessionStorage.removeItem("aptk.token"); return; }
  sessionStorage.setItem("aptk.token", token);
  S.me = r.data;
  S.config = (await api("GET", "/api/config")).data;
  $("who").textContent = S.me.name + " (" + S.me.role + ")";
  $("login").hidden = true;
  keyHints();
  fill($("add-world"), S.config.worlds);
  fill($("ed-world"), S.config.worlds, "(no world: perception and annotation only)");
  fill($("ed-btype"), S.config.behaviors);
  fill($("s-class"), S.config.classes, "any class");
  fill($("s-relation"), S.config.relations, "any relation");
  fill($("s-behavior"), S.config.behaviors, "any behavior");
  fill($("s-status"), ["base", "submitted", "approved", "rejected"], "any status");
  show("queue");
}

function show(view) {
  if (!S.me) return;
  S.view = view;
  for (const v of ["queue", "annotate", "review", "corpus", "agreement", "retrain"]) $("view-" + v).hidden = v !== view;
  for (const b of document.querySelectorAll("#nav button")) b.classList.toggle("on", b.dataset.view === view);
  if (view === "queue") loadQueue();
  if (view === "review") loadReview();
  if (view === "corpus") search();
  if (view === "agreement") loadAgreement();
  if (view === "retrain") pollRetrain();
}

// ---- queue ----------------------------------------------------------------------------------------
async function loadQueue() {
  const r = await api("GET", "/api/queue");
  if (!r.ok) return toast(r.data.error, true);
  S.queue = r.data.items;
  const list = $("queue-list");
  list.replaceChildren(...S.queue.map((it) => h("li", {},
    h("button", { type: "button", class: "item", "data-id": it.id, on: { click: () => openExample(it.id) } },
      h("code", { text: it.id }), " ", h("span", { class: "score", text: it.uncertainty.toFixed(3) }), " ",
      it.double ? h("span", { class: "tag", text: "2 annotators" }) : null, " ",
      h("span", { class: "text", text: it.text }), " ",
      h("span", { class: "muted", text: (it.context && it.context.world) || "inline world" })))));
  if (!S.queue.length) list.append(h("li", { class: "muted", text: "nothing waiting; add instructions above or with `aptk annotate queue add`" }));
}
async function nextItem() {
  await loadQueue();
  if (S.queue.length) openExample(S.queue[0].id);
  else { show("queue"); toast("the queue is empty"); }
}

// ---- the editor -----------------------------------------------------------------------------------
function clone(x) { return JSON.parse(JSON.stringify(x)); }
function docFromProposal(p, id) {
  return { id, text: p.text, tree: p.tree, context: p.context, groundings: clone(p.groundings) };
}
async function openExample(id, target) {
  const r = await api("GET", "/api/examples/" + encodeURIComponent(id) + (target ? "?target=" + target : ""));
  if (!r.ok) return toast(r.data.error, true);
  const d = r.data;
  const doc = d.doc ? { id, text: d.doc.text, tree: d.doc.tree, context: d.doc.context, groundings: d.doc.groundings } : docFromProposal(d.proposal, id);
  S.ed = { id, version: d.version, target: d.target === "base" ? null : (target || null), where: d.target, doc,
           proposal: d.proposal, sel: "0", errors: [], warnings: d.proposal.warnings || [], validated: null, undo: [] };
  show("annotate");
  renderEditor();
}
function edit(fn) {
  S.ed.undo.push(clone(S.ed.doc));
  if (S.ed.undo.length > 100) S.ed.undo.shift();
  fn(S.ed.doc);
  S.ed.validated = null;
  renderEditor();
}
function undo() {
  if (!S.ed || !S.ed.undo.length) return toast("nothing to undo");
  S.ed.doc = S.ed.undo.pop();
  S.ed.validated = null;
  renderEditor();
}
function phraseLabel(path) {
  const p = S.ed.proposal.phrases.find((x) => x.path === path);
  return p ? p.label : "";
}
function rootBehavior(doc) {
  const g = (doc.groundings["0"] || {}).behavior || [];
  for (const sym of g) {
    const m = /^(navigate|retrieve|pickup)\((.+)\)$/.exec(sym);
    if (m) return { type: m[1], target: m[2] };
  }
  return null;
}
function setBehavior(type, target) {
  edit((doc) => {
    for (const ph of S.ed.proposal.phrases) {
      if (ph.label !== "S" && ph.label !== "VP") continue;
      const g = doc.groundings[ph.path] || (doc.groundings[ph.path] = {});
      g.behavior = [type + "(" + target + ")"];
    }
  });
}
function toggle(path, layer, sym) {
  edit((doc) => {
    const g = doc.groundings[path] || (doc.groundings[path] = {});
    const cur = new Set(g[layer] || []);
    if (cur.has(sym)) cur.delete(sym); else cur.add(sym);
    g[layer] = [...cur].sort();
  });
}
async function reground(text, tree, context) {
  const r = await api("POST", "/api/propose", { text, tree, context });
  if (!r.ok) return toast(r.data.error, true);
  S.ed.undo.push(clone(S.ed.doc));
  S.ed.proposal = r.data;
  S.ed.doc = docFromProposal(r.data, S.ed.id);
  S.ed.warnings = r.data.warnings || [];
  S.ed.sel = "0";
  S.ed.validated = null;
  renderEditor();
}

function keyHints() {
  // the shortcuts are shown on the buttons they stand for, and follow the user's own key choices
  for (const [id, label, action] of [["btn-undo", "Undo", "undo"], ["btn-validate", "Validate", "validate"], ["btn-submit", "Submit & next", "submit"]])
    $(id).textContent = label + " (" + S.keys[action] + ")";
  $("help-btn").textContent = "Shortcuts (" + S.keys.help + ")";
}

function renderEditor() {
  const ed = S.ed;
  if (!ed) return;
  keyHints();
  const doc = ed.doc, p = ed.proposal;
  $("ed-id").textContent = ed.id;
  $("ed-version").textContent = "version " + ed.version;
  $("ed-target").textContent = ed.where === "second" ? "(your own version: this example has two annotators)" : ed.where === "base" ? "(base example: read only)" : "";
  $("ed-text").value = doc.text;
  $("ed-tree").value = doc.tree;
  $("ed-world").value = (doc.context && doc.context.world) || "";
  $("ed-probs").textContent = "p(perception) " + p.probabilities.perception.toFixed(3) + "  p(annotation) " + p.probabilities.annotation.toFixed(3);
  $("warnings").replaceChildren(...ed.warnings.map((w) => h("li", { text: w })));
  const general = ed.errors.filter((e) => !p.phrases.some((x) => x.path === e.path));
  $("general-errors").replaceChildren(...general.map((e) => h("li", { text: e.message })));
  const list = $("phrases");
  list.replaceChildren(...p.phrases.map((ph) => renderPhrase(ph)));
  const b = rootBehavior(doc);
  $("ed-btype").value = b ? b.type : "";
  $("ed-btarget").textContent = b ? b.target : "-";
  $("ed-bprob").textContent = p.behavior ? "model: " + p.behavior.type + "(" + p.behavior.target + ") p " + p.behavior.p.toFixed(3) : "";
  $("alternatives").textContent = p.alternatives.length ? "alternatives: " + p.alternatives.map((a) => a.type + "(" + a.target + ") " + a.p.toFixed(3)).join(", ") : "";
  renderMap(p.map, b && b.target);
  const vs = $("valid-state");
  vs.textContent = ed.validated === null ? "not validated yet" : ed.validated ? "valid" : ed.errors.length + " problem(s): fix them to submit";
  vs.className = ed.validated === false ? "bad" : ed.validated ? "good" : "muted";
  $("btn-submit").disabled = ed.validated === false || ed.where === "base";
  $("conflict").hidden = !ed.conflict;
}

function renderPhrase(ph) {
  const ed = S.ed;
  const g = ed.doc.groundings[ph.path] || {};
  const errs = ed.errors.filter((e) => e.path === ph.path);
  const li = h("li", { class: "phrase" + (ph.path === ed.sel ? " sel" : "") + (errs.length ? " has-err" : ""), "data-path": ph.path, style: { marginLeft: ph.depth * 14 + "px" } });
  li.append(h("button", { type: "button", class: "ph-head", on: { click: () => { ed.sel = ph.path; renderEditor(); } } },
    h("b", { text: ph.label }), " ", h("span", { text: ph.text }), " ", h("code", { class: "muted", text: ph.path })));
  for (const e of errs) li.append(h("div", { class: "err", text: e.message }));
  if (ph.path === ed.sel) {
    for (const layer of ["perception", "annotation", "behavior"]) {
      if (!(layer in g) && !(ed.proposal.chips[ph.path] || {})[layer]) continue;
      const chips = (ed.proposal.chips[ph.path] || {})[layer] || [];
      const have = new Set(g[layer] || []);
      const shown = new Map(chips.map((c) => [c.symbol, c.p]));
      for (const sym of have) if (!shown.has(sym)) shown.set(sym, null);
      const row = h("div", { class: "layer" }, h("span", { class: "lbl", text: layer }));
      for (const [sym, prob] of shown) {
        row.append(h("button", { type: "button", class: "chip" + (have.has(sym) ? " on" : ""), "aria-pressed": have.has(sym) ? "true" : "false",
          "data-layer": layer, "data-symbol": sym, on: { click: () => toggle(ph.path, layer, sym) } },
          sym, prob === null ? "" : h("small", { text: " " + prob.toFixed(2) })));
      }
      const add = h("input", { class: "add-sym", "aria-label": "add a " + layer + " symbol", placeholder: "+ symbol", size: 12 });
      add.addEventListener("keydown", (ev) => { if (ev.key === "Enter" && add.value.trim()) { ev.preventDefault(); toggle(ph.path, layer, add.value.trim()); } });
      row.append(add);
      li.append(row);
    }
  }
  return li;
}

const COLORS = ["#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f", "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"];
function classColor(c) { let x = 0; for (const ch of c) x = (x * 31 + ch.charCodeAt(0)) >>> 0; return COLORS[x % COLORS.length]; }

function renderMap(m, target) {
  const svg = $("map");
  svg.replaceChildren();
  if (!m) {
    svg.setAttribute("viewBox", "0 0 100 100");
    const t = s("text", { x: 5, y: 50, class: "lbl" });
    t.textContent = "no world: the example teaches perception and annotation only";
    svg.append(t);
    $("relations").textContent = "";
    return;
  }
  const [x0, y0, x1, y1] = m.bounds;
  svg.setAttribute("viewBox", x0 + " " + (-y1) + " " + (x1 - x0) + " " + (y1 - y0));
  const grid = s("g", { class: "grid" });
  for (let x = Math.ceil(x0); x <= x1; x++) grid.append(s("line", { x1: x, y1: -y1, x2: x, y2: -y0 }));
  for (let y = Math.ceil(y0); y <= y1; y++) grid.append(s("line", { x1: x0, y1: -y, x2: x1, y2: -y }));
  svg.append(grid);
  const robot = s("path", { d: `M ${m.robot.x + 0.3} ${-m.robot.y} L ${m.robot.x - 0.2} ${-m.robot.y - 0.18} L ${m.robot.x - 0.2} ${-m.robot.y + 0.18} Z`, class: "robot" });
  svg.append(robot);
  const objs = [...m.objects].sort((a, b) => b.sx * b.sy - a.sx * a.sy);  // small ones last, on top
  const rels = {};
  for (const r of m.relations) (rels[r.subject] = rels[r.subject] || []).push(r.relation + " " + r.reference);
  for (const o of objs) {
    const w = Math.max(o.sx, 0.16), hgt = Math.max(o.sy, 0.16);
    const g = s("g", { class: "obj" + (o.id === target ? " target" : "") + (o.predicted ? " predicted" : ""), "data-id": o.id, tabindex: "-1",
      transform: `translate(${o.x} ${-o.y}) rotate(${(-o.yaw * 180) / Math.PI})` });
    g.append(s("rect", { x: -w / 2, y: -hgt / 2, width: w, height: hgt, rx: 0.03, fill: classColor(o.class) }));
    const t = s("title", {});
    t.textContent = o.id + " (" + o.class + ")" + (rels[o.id] ? ": " + rels[o.id].join(", ") : "") + (o.predicted ? " [hypothesized]" : "");
    g.append(t);
    g.addEventListener("click", (ev) => (ev.shiftKey ? togglePredicted(o.id) : pickTarget(o.id)));
    svg.append(g);
  }
  const held = new Set(m.relations.filter((r) => r.relation === "inside" || r.relation === "on").map((r) => r.subject));
  for (const o of objs) {
    const half = Math.max(o.sy, 0.16) / 2;
    const y = held.has(o.id) ? -o.y + half + 0.2 : -o.y - half - 0.06;  // objects in or on others: label below
    const lbl = s("text", { x: o.x, y, class: "lbl" + (o.id === target ? " target" : "") });
    lbl.textContent = o.id;
    svg.append(lbl);
  }
  $("relations").replaceChildren(...m.relations.map((r) => h("span", { class: "rel", text: r.subject + " " + r.relation + " " + r.reference })));
}
function pickTarget(id) {
  const b = rootBehavior(S.ed.doc);
  setBehavior(b ? b.type : (S.ed.proposal.behavior || { type: "navigate" }).type, id);
}
function togglePredicted(id) {
  // a hypothesized object is one the robot has not seen (the context's "predicted" list); the models
  // ground differently then, so the proposal is made again for the new context (undo brings it back)
  const c = clone(S.ed.doc.context || {});
  const set = new Set(c.predicted || []);
  if (set.has(id)) set.delete(id); else set.add(id);
  if (set.size) c.predicted = [...set].sort(); else delete c.predicted;
  const keep = rootBehavior(S.ed.doc);
  reground(S.ed.doc.text, S.ed.doc.tree, c).then(() => {
    // the annotator's choice of behavior stays (the new proposal is one undo away)
    if (!keep || !S.ed.proposal.map || !S.ed.proposal.map.objects.some((o) => o.id === keep.target)) return;
    for (const ph of S.ed.proposal.phrases)
      if ((ph.label === "S" || ph.label === "VP") && S.ed.doc.groundings[ph.path]) S.ed.doc.groundings[ph.path].behavior = [keep.type + "(" + keep.target + ")"];
    renderEditor();
  });
}
function cycleTarget(step) {
  const m = S.ed && S.ed.proposal.map;
  if (!m) return;
  const ids = m.objects.map((o) => o.id);
  const b = rootBehavior(S.ed.doc);
  const i = b ? ids.indexOf(b.target) : -1;
  pickTarget(ids[(i + step + ids.length) % ids.length]);
}
function setType(t) {
  const b = rootBehavior(S.ed.doc);
  if (b) setBehavior(t, b.target);
}
function moveSel(step) {
  const ps = S.ed.proposal.phrases.map((p) => p.path);
  S.ed.sel = ps[(ps.indexOf(S.ed.sel) + step + ps.length) % ps.length];
  renderEditor();
  const el = document.querySelector(`#phrases li[data-path="${S.ed.sel}"]`);
  if (el) el.scrollIntoView({ block: "nearest" });
}

async function validate() {
  const r = await api("POST", "/api/validate", { example: S.ed.doc });
  if (!r.ok) { toast(r.data.error, true); return false; }
  S.ed.errors = r.data.errors;
  S.ed.warnings = [...new Set([...(S.ed.proposal.warnings || []), ...r.data.warnings])];
  S.ed.validated = r.data.ok;
  const bad = S.ed.errors.find((e) => S.ed.proposal.phrases.some((p) => p.path === e.path));
  if (bad) S.ed.sel = bad.path;
  renderEditor();
  return r.data.ok;
}
async function submit(force) {
  const ed = S.ed;
  if (!ed || ed.where === "base") return;
  if (!force && !(await validate())) return toast("not saved: the example has problems (shown beside their phrases)", true);
  const r = await api("PUT", "/api/examples/" + encodeURIComponent(ed.id), { example: ed.doc, version: ed.version, target: ed.target });
  if (r.status === 409) {
    ed.conflict = r.data.current;
    $("conflict-msg").textContent = r.data.error;
    $("conflict-mine").textContent = describe(ed.doc);
    $("conflict-theirs").textContent = r.data.current ? describe(r.data.current) : "(deleted)";
    renderEditor();
    return toast("conflict: someone saved a newer version", true);
  }
  if (r.status === 422) {
    ed.errors = r.data.errors; ed.validated = false; renderEditor();
    return toast(r.data.error, true);
  }
  if (!r.ok) return toast(r.data.error, true);
  toast("saved " + ed.id + " (version " + r.data.version + ")");
  S.ed.conflict = null;
  if (S.review && S.review.id === ed.id) { S.ed = null; show("review"); return; }
  nextItem();
}
function describe(d) {
  const root = (d.groundings && d.groundings["0"]) || {};
  const o = d.origin || {};
  return [d.text, d.tree, "perception: " + (root.perception || []).join(", "), "annotation: " + (root.annotation || []).join(", "),
          "behavior: " + (root.behavior || []).join(", "), o.edited_by ? "by " + o.edited_by + " at " + o.edited_at + ", version " + o.version : ""].join("\n");
}
function takeTheirs() {
  const cur = S.ed.conflict;
  S.ed.undo.push(clone(S.ed.doc));
  S.ed.doc = { id: S.ed.id, text: cur.text, tree: cur.tree, context: cur.context, groundings: cur.groundings };
  S.ed.version = cur.origin.version;
  S.ed.conflict = null;
  S.ed.validated = null;
  reground(cur.text, cur.tree, cur.context).then(() => {
    S.ed.doc.groundings = clone(cur.groundings);
    renderEditor();
  });
}
function keepMine() {
  S.ed.version = S.ed.conflict.origin.version;  // an explicit choice to replace what is on disk
  S.ed.conflict = null;
  submit();
}

// ---- review ---------------------------------------------------------------------------------------
async function loadReview() {
  const r = await api("GET", "/api/examples?status=submitted");
  if (!r.ok) return toast(r.data.error, true);
  const list = $("review-list");
  list.replaceChildren(...r.data.examples.map((e) => h("li", {},
    h("button", { type: "button", class: "item", "data-id": e.id, on: { click: () => openReview(e.id) } },
      h("code", { text: e.id }), " ", h("span", { class: "text", text: e.text }), " ",
      h("span", { class: "muted", text: "by " + (e.annotator || "?") }), e.double ? h("span", { class: "tag", text: "2" }) : null))));
  if (!r.data.examples.length) list.append(h("li", { class: "muted", text: "nothing to review" }));
  if (S.review) openReview(S.review.id);
  else $("review-detail").replaceChildren();
}
let reviewSeq = 0;  // only the newest openReview renders: a re-render under a click would swallow it
async function openReview(id) {
  const seq = ++reviewSeq;
  const r = await api("GET", "/api/examples/" + encodeURIComponent(id) + "/versions");
  if (seq !== reviewSeq) return;
  if (!r.ok) return toast(r.data.error, true);
  const v = r.data;
  if (!v.example) { S.review = null; return; }
  S.review = { id, version: v.example.origin.version };
  const det = $("review-detail");
  const canReview = S.me.role === "reviewer";
  const comment = h("input", { id: "review-comment", "aria-label": "review comment", placeholder: "comment (needed to reject)", size: 40 });
  const cols = Object.entries(v.annotators);
  det.replaceChildren(
    h("h3", {}, h("code", { text: id }), " ", h("span", { text: v.example.text })),
    h("pre", { class: "doc", text: describe(v.example) }),
    cols.length >= 2 ? h("div", { class: "adjudicate" }, h("h4", { text: "Adjudication: the two annotators' versions" }),
      h("div", { class: "cols" }, ...cols.map(([user, d]) => h("div", { class: "version", "data-user": user },
        h("h5", { text: user }), h("pre", { text: describe(d) }),
        canReview ? h("button", { type: "button", on: { click: () => useVersion(id, d) } }, "Use " + user + "'s version") : null)))) : null,
    h("div", { class: "row" }, comment,
      h("button", { type: "button", id: "btn-approve", disabled: !canReview, on: { click: () => doReview("approve") } }, "Approve (" + S.keys.approve + ")"),
      h("button", { type: "button", id: "btn-reject", disabled: !canReview, on: { click: () => doReview("reject") } }, "Reject (" + S.keys.reject + ")"),
      h("button", { type: "button", id: "btn-edit", on: { click: () => openExample(id, "example") } }, "Edit")),
    canReview ? null : h("p", { class: "muted", text: "approving needs the reviewer role" }));
}
async function doReview(action) {
  if (!S.review) return;
  const comment = ($("review-comment") || {}).value || "";
  const r = await api("POST", "/api/examples/" + encodeURIComponent(S.review.id) + "/review", { action, version: S.review.version, comment });
  if (!r.ok) return toast(r.data.error, true);
  toast((action === "approve" ? "approved " : "rejected ") + S.review.id);
  S.review = null;
  loadReview();
}
async function useVersion(id, d) {
  await openExample(id, "example");
  edit((doc) => { doc.text = d.text; doc.tree = d.tree; doc.context = d.context; doc.groundings = clone(d.groundings); });
}

// ---- corpus, agreement, retrain --------------------------------------------------------------------
async function search() {
  const q = new URLSearchParams({ text: $("s-text").value, class: $("s-class").value, relation: $("s-relation").value,
    behavior: $("s-behavior").value, status: $("s-status").value, annotator: $("s-annotator").value, limit: 300 });
  const [r, st] = await Promise.all([api("GET", "/api/examples?" + q), api("GET", "/api/stats")]);
  if (!r.ok) return toast(r.data.error, true);
  $("s-count").textContent = r.data.total + " examples" + (r.data.total > r.data.examples.length ? " (first " + r.data.examples.length + " shown)" : "");
  $("s-results").replaceChildren(h("tr", {}, ...["id", "text", "status", "annotator", "behavior", "classes"].map((t) => h("th", { text: t }))),
    ...r.data.examples.map((e) => h("tr", {}, h("td", {}, h("button", { type: "button", class: "link", on: { click: () => openExample(e.id, S.me.role === "reviewer" ? "example" : null) } }, e.id)),
      h("td", { text: e.text }), h("td", { text: e.status }), h("td", { text: e.annotator || "" }), h("td", { text: e.behavior || "" }), h("td", { text: e.classes.join(" ") }))));
  if (st.ok) renderStats(st.data);
}
function bars(title, counts) {
  const max = Math.max(1, ...Object.values(counts));
  return h("div", { class: "bars" }, h("h4", { text: title }), ...Object.entries(counts).map(([k, v]) => h("div", { class: "bar" + (v ? "" : " zero") },
    h("span", { class: "k", text: k }), h("span", { class: "b", style: { width: Math.round((100 * v) / max) + "%" } }), h("span", { class: "v", text: String(v) }))));
}
function renderStats(st) {
  $("stats").replaceChildren(h("p", { text: st.examples + " examples; classes " + st.coverage.classes + ", relations " + st.coverage.relations + ", " + st.coverage.verbs + " verbs" }),
    bars("status", st.status), bars("behaviors", st.behaviors), bars("relations", st.relations), bars("classes", st.classes), bars("verbs", st.verbs));
}
async function loadAgreement() {
  const r = await api("GET", "/api/agreement");
  if (!r.ok) return toast(r.data.error, true);
  const a = r.data;
  $("agree-table").replaceChildren(h("tr", {}, ...["layer", "examples", "exact match", "Cohen's kappa"].map((t) => h("th", { text: t }))),
    ...Object.entries(a.layers).map(([l, m]) => h("tr", { "data-layer": l }, h("td", { text: l }), h("td", { text: String(m.examples) }),
      h("td", { text: m.exact_match === null ? "-" : (100 * m.exact_match).toFixed(1) + "%" }), h("td", { text: m.kappa === null ? "-" : m.kappa.toFixed(3) }))));
  $("agree-items").replaceChildren(...a.items.map((it) => h("li", {}, h("button", { type: "button", class: "item", on: { click: () => { S.review = { id: it.id }; show("review"); } } },
    h("code", { text: it.id }), " " + it.annotators.join(" / ") + " ", h("span", { class: it.same ? "good" : "bad", text: it.same ? "agree" : "differ" })))));
}
async function pollRetrain() {
  const r = await api("GET", "/api/retrain");
  if (!r.ok) return;
  const st = r.data;
  $("retrain-progress").value = st.state === "running" ? st.progress || 0 : st.state === "done" ? 1 : 0;
  $("retrain-state").textContent = st.state + (st.stage && st.state === "running" ? ": " + st.stage + " (progress estimated from the last run)" : "") + (st.error ? ": " + st.error : "") +
    (st.examples ? "; " + st.examples + " examples" : "");
  const rows = [];
  for (const [k, fig] of [["before", st.before], ["after", st.after]]) {
    if (!fig) continue;
    for (const [m, v] of Object.entries(fig.models)) rows.push(h("tr", {}, h("td", { text: k }), h("td", { text: m }), h("td", { text: (100 * v.root_accuracy).toFixed(1) + "%" }), h("td", { text: (100 * v.complete_accuracy).toFixed(1) + "%" })));
  }
  $("retrain-table").replaceChildren(h("tr", {}, ...["", "model", "root accuracy (CV)", "complete accuracy (CV)"].map((t) => h("th", { text: t }))), ...rows);
  clearTimeout(S.retrainTimer);
  if (st.state === "running" && S.view === "retrain") S.retrainTimer = setTimeout(pollRetrain, 1000);
}

// ---- keys -----------------------------------------------------------------------------------------
const ACTIONS = {
  next_item: () => nextItem(), submit: () => S.view === "annotate" && submit(), validate: () => S.view === "annotate" && validate(),
  undo: () => S.view === "annotate" && undo(), next_phrase: () => S.view === "annotate" && moveSel(1), prev_phrase: () => S.view === "annotate" && moveSel(-1),
  next_target: () => S.view === "annotate" && cycleTarget(1), prev_target: () => S.view === "annotate" && cycleTarget(-1),
  navigate: () => S.view === "annotate" && setType("navigate"), retrieve: () => S.view === "annotate" && setType("retrieve"),
  pickup: () => S.view === "annotate" && setType("pickup"), edit_tree: () => S.view === "annotate" && $("ed-tree").focus(),
  edit_text: () => S.view === "annotate" && $("ed-text").focus(), approve: () => S.view === "review" && doReview("approve"),
  reject: () => S.view === "review" && ($("review-comment").value ? doReview("reject") : $("review-comment").focus()),
  view_queue: () => show("queue"), view_review: () => show("review"), view_corpus: () => show("corpus"),
  view_agreement: () => show("agreement"), view_retrain: () => show("retrain"), help: () => openHelp(),
  hypothesize: () => { const b = S.view === "annotate" && rootBehavior(S.ed.doc); if (b) togglePredicted(b.target); },
};
function onKey(ev) {
  const tag = (ev.target.tagName || "").toLowerCase();
  if (ev.key === "Escape" && tag !== "body") { ev.target.blur(); return; }
  if (tag === "input" || tag === "textarea" || tag === "select" || ev.ctrlKey || ev.metaKey || ev.altKey || !S.me || $("help").open) return;
  for (const [action, key] of Object.entries(S.keys)) {
    if (ev.key === key) { ev.preventDefault(); ACTIONS[action](); return; }
  }
}
function openHelp() {
  const rows = Object.keys(DEFAULT_KEYS).map((a) => {
    const inp = h("input", { class: "key", value: S.keys[a], size: 3, "aria-label": "key for " + KEY_HELP[a], readonly: true });
    inp.addEventListener("keydown", (ev) => {
      if (ev.key === "Tab" || ev.key === "Escape") return;
      ev.preventDefault();
      S.keys[a] = ev.key; inp.value = ev.key;
      localStorage.setItem("aptk.keys", JSON.stringify(S.keys));
      keyHints();
    });
    return h("tr", {}, h("td", {}, inp), h("td", { text: KEY_HELP[a] }));
  });
  $("keys-table").replaceChildren(...rows);
  $("help").showModal();
}

// ---- wiring ---------------------------------------------------------------------------------------
document.addEventListener("DOMContentLoaded", () => {
  $("login-form").addEventListener("submit", (ev) => { ev.preventDefault(); signIn($("token").value.trim()); });
  for (const b of document.querySelectorAll("#nav button")) b.addEventListener("click", () => (b.dataset.view === "annotate" && !S.ed ? nextItem() : show(b.dataset.view)));
  $("add-form").addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const r = await api("POST", "/api/queue", { text: $("add-text").value, context: { world: $("add-world").value } });
    if (!r.ok) return toast(r.data.error, true);
    $("add-text").value = "";
    toast("queued " + r.data.items[0].id);
    loadQueue();
  });
  $("text-form").addEventListener("submit", (ev) => { ev.preventDefault(); const t = $("ed-text").value; reground(t, null, S.ed.doc.context).then(() => { S.ed.doc.text = S.ed.proposal.text; }); });
  $("tree-form").addEventListener("submit", (ev) => { ev.preventDefault(); const d = S.ed.doc; reground(d.text, $("ed-tree").value, d.context).then(() => { S.ed.doc.text = d.text; renderEditor(); }); });
  $("ed-world").addEventListener("change", () => { const d = S.ed.doc; const w = $("ed-world").value; reground(d.text, d.tree, w ? { world: w } : {}); });
  $("ed-btype").addEventListener("change", () => setType($("ed-btype").value));
  $("btn-undo").addEventListener("click", undo);
  $("btn-validate").addEventListener("click", validate);
  $("btn-submit").addEventListener("click", () => submit());
  $("btn-take-theirs").addEventListener("click", takeTheirs);
  $("btn-keep-mine").addEventListener("click", keepMine);
  $("search-form").addEventListener("submit", (ev) => { ev.preventDefault(); search(); });
  $("btn-retrain").addEventListener("click", async () => { const r = await api("POST", "/api/retrain", {}); if (!r.ok) toast(r.data.error, true); pollRetrain(); });
  $("btn-retrain-stop").addEventListener("click", async () => { await api("POST", "/api/retrain/stop", {}); pollRetrain(); });
  $("help-btn").addEventListener("click", openHelp);
  $("help-close").addEventListener("click", () => $("help").close());
  $("keys-reset").addEventListener("click", () => { S.keys = Object.assign({}, DEFAULT_KEYS); localStorage.removeItem("aptk.keys"); keyHints(); openHelp(); });
  document.addEventListener("keydown", onKey);
  if (S.token) signIn(S.token); else $("token").focus();
});
