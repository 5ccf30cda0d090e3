// The page of `semmap serve`: draws what the JSON API says, changes the model only
// through it. All text from the model (label texts above all) is set with
// textContent, never as HTML.
"use strict";

const SVG = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);
const view = {
  state: null,        // GET /api/state (or the state part of the last event)
  map: null,          // GET /api/map/{env} of the selected environment
  env: null,          // the selected environment
  follow: true,       // show the environment being mapped
  node: null,         // the selected node: pinned (with view.pinEnv) while a person names it
  pinEnv: null,       // the environment of the selected node; following waits while one is selected
  questions: [],      // GET /api/suggestions: the places whose names would help most
  asking: false,      // walking a person through the questions
  path: null,         // {nodes, length, to} of the last path query
  version: -1,        // version of the last event drawn
};
let token = sessionStorage.getItem("semmap-token");
const fromHash = /(?:^#|&)token=([^&]+)/.exec(location.hash);
if (fromHash) {
  token = decodeURIComponent(fromHash[1]);
  sessionStorage.setItem("semmap-token", token);
  history.replaceState(null, "", location.pathname + location.search);
}

function el(tag, attrs, text) {
  const e = tag.startsWith("svg:") ? document.createElementNS(SVG, tag.slice(4)) : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

function showError(message) {
  const box = $("error");
  box.textContent = message;
  box.hidden = false;
  clearTimeout(showError.timer);
  showError.timer = setTimeout(() => { box.hidden = true; }, 6000);
}

async function api(method, url, body) {
  const headers = {};
  if (body !== undefined) headers["Content-Type"] = "application/json";
  if (token && method !== "GET") headers["Authorization"] = "Bearer " + token;
  let response;
  try {
    response = await fetch(url, {method, headers, body: body === undefined ? undefined : JSON.stringify(body)});
  } catch (err) {
    showError("the server does not answer (" + err.message + ")");
    throw err;
  }
  const data = await response.json().catch(() => ({error: response.statusText}));
  if (response.status === 401 && method !== "GET" && !api.asked) {
    // the server needs its token (one given with --token-file is never printed): ask once per try
    api.asked = true;
    try {
      const given = window.prompt("This page needs the server's token to change the model:");
      if (given) {
        token = given.trim();
        sessionStorage.setItem("semmap-token", token);
        return await api(method, url, body);
      }
    } finally {
      api.asked = false;
    }
  }
  if (!response.ok) {
    showError(data.error || ("error " + response.status));
    throw new Error(data.error);
  }
  return data;
}

// Event handlers that call the API: a failed request is already shown to the person
// (showError), so it must not also surface as an unhandled rejection.
const safely = (handler) => (...args) => { handler(...args).catch(() => {}); };

const mapUrl = (env) => "/api/map/" + env.split("/").map(encodeURIComponent).join("/");

// ------------------------------------------------------------------ categories
function clusterById() {
  const out = new Map();
  for (const c of (view.state ? view.state.clusters : [])) out.set(c.id, c);
  return out;
}
const clusterTitle = (c) => (c && c.name) || (c ? "category " + c.id : "no category yet");
const objectsText = (objects) => objects.filter(([, v]) => v >= 0.005).map(([o, v]) => o.replace(/_/g, " ") + " " + v.toFixed(2)).join(", ");

// ------------------------------------------------------------------------- map
function drawMap() {
  const svg = $("map");
  svg.replaceChildren();
  const map = view.map;
  const nodes = map ? map.nodes : [];
  $("empty").hidden = nodes.length > 0;
  $("scale").hidden = nodes.length === 0;
  if (!nodes.length) return;
  const xs = nodes.map((n) => n.x), ys = nodes.map((n) => -n.y);
  let x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const pad = Math.max(x1 - x0, y1 - y0, 2) * 0.05 + 0.5;
  x0 -= pad; x1 += pad; y0 -= pad; y1 += pad;
  fitHeight((y1 - y0) / (x1 - x0));
  svg.setAttribute("viewBox", `${x0} ${y0} ${x1 - x0} ${y1 - y0}`);
  svg.setAttribute("preserveAspectRatio", "xMidYMid meet");
  const box = svg.getBoundingClientRect();
  const metresPerPixel = Math.max((x1 - x0) / Math.max(box.width, 1), (y1 - y0) / Math.max(box.height, 1));
  const px = (p) => p * metresPerPixel;
  const clusters = clusterById();
  const edges = el("svg:g", {class: "edges", "stroke-width": px(1.5)});
  for (const [i, j] of map.edges) {
    const a = nodes[i], b = nodes[j];
    edges.append(el("svg:line", {class: "edge", x1: a.x, y1: -a.y, x2: b.x, y2: -b.y}));
  }
  svg.append(edges);
  const radius = window.innerWidth <= 760 ? 7 : 5;  // a finger needs a larger target than a mouse
  const group = el("svg:g", {class: "nodes", "stroke-width": px(1)});
  for (const n of nodes) {
    const c = clusters.get(n.cluster);
    const dot = el("svg:circle", {class: "node" + (view.node === n.id ? " selected" : ""), cx: n.x, cy: -n.y,
                                  r: px((view.node === n.id ? 2 : 0) + radius), fill: c ? c.color : "#cccccc",
                                  "data-node": n.id});
    if (view.node === n.id) dot.setAttribute("stroke-width", px(2.5));
    group.append(dot);
  }
  svg.append(group);
  const tags = el("svg:g", {class: "tags", "font-size": px(13)});
  for (const t of (map.tags || [])) {
    const text = el("svg:text", {class: "tag", x: t.x, y: -t.y - px(9), "text-anchor": "middle",
                                 "stroke-width": px(3)}, t.text);
    tags.append(text);
  }
  svg.append(tags);
  for (const q of view.questions) {
    if (q.environment !== view.env || q.node >= nodes.length) continue;
    svg.append(el("svg:circle", {class: "question", cx: nodes[q.node].x, cy: -nodes[q.node].y, r: px(radius + 5),
                                 "stroke-width": px(1.5), "data-node": q.node}));
  }
  if (view.path && view.path.env === view.env) {  // over the nodes, so that a short path shows on a phone too
    const points = view.path.nodes.filter((k) => k < nodes.length).map((k) => `${nodes[k].x},${-nodes[k].y}`);
    svg.append(el("svg:polyline", {class: "path", points: points.join(" "), "stroke-width": px(4)}));
  }
  const robotHere = view.state && view.env === view.state.current_environment;
  if (robotHere && map.current_node !== null && map.current_node < nodes.length) {
    const r = nodes[map.current_node];
    svg.append(el("svg:circle", {class: "robot", cx: r.x, cy: -r.y, r: px(10), "stroke-width": px(2.5)}));
  }
  drawScale(metresPerPixel);
}

// On a narrow screen the map box takes the map's shape (no empty bands above and below).
function fitHeight(aspect) {
  const box = $("mapbox");
  if (window.innerWidth > 760) { box.style.height = ""; return; }
  const width = box.clientWidth || window.innerWidth;
  box.style.height = Math.round(Math.min(Math.max(width * aspect, 220), window.innerHeight * 0.65)) + "px";
}

function drawScale(metresPerPixel) {
  const target = 110 * metresPerPixel;  // about 110 px
  const step = Math.pow(10, Math.floor(Math.log10(target)));
  const length = [5, 2, 1].map((k) => k * step).find((l) => l <= target) || step;
  $("scale").querySelector(".bar").style.width = (length / metresPerPixel) + "px";
  $("scale").querySelector("span").textContent = (length >= 1 ? length : length.toFixed(1)) + " m";
}

function nodeInfo(n) {
  const c = clusterById().get(n.cluster);
  return {title: `node ${n.id} · ${n.name ? "called " + n.name : "no name yet"} · ${clusterTitle(c)}`,
          objects: n.objects.length ? objectsText(n.objects) : "no object seen"};
}

$("map").addEventListener("mousemove", (event) => {
  const id = event.target.getAttribute && event.target.getAttribute("data-node");
  const tip = $("tooltip");
  if (id === null || !view.map) { tip.hidden = true; return; }
  const info = nodeInfo(view.map.nodes[Number(id)]);
  tip.replaceChildren(el("strong", {}, info.title), el("br"), document.createTextNode(info.objects));
  const box = $("mapbox").getBoundingClientRect();
  tip.hidden = false;
  tip.style.left = Math.min(event.clientX - box.left + 12, box.width - tip.offsetWidth - 4) + "px";
  tip.style.top = Math.max(event.clientY - box.top - tip.offsetHeight - 8, 4) + "px";
});
$("map").addEventListener("mouseleave", () => { $("tooltip").hidden = true; });
$("map").addEventListener("click", (event) => {
  const id = event.target.getAttribute && event.target.getAttribute("data-node");
  if (id === null) return;
  select(view.env, Number(id));
});

// Selecting a place pins it: the panel, and the name typed there, stay with that
// place of that map while the map grows or the robot moves on (following waits).
function select(env, node) {
  view.pinEnv = env;
  view.node = node;
  view.path = null;
  drawAll();
}
function unselect() {
  view.node = null;
  view.pinEnv = null;
  view.asking = false;
  drawAll();
}

// ---------------------------------------------------------------------- panels
function drawNodePanel() {
  const panel = $("node-panel");
  const shown = view.map && view.pinEnv === view.env;
  const n = shown && view.node !== null ? view.map.nodes[view.node] : null;
  panel.hidden = !n;
  $("pinned-note").hidden = !n || !view.follow;
  if (!n) return;
  const c = clusterById().get(n.cluster);
  $("node-title").textContent = `Node ${n.id} of ${view.pinEnv}`;
  $("node-name").textContent = n.name ? `called ${n.name}` : "no name yet";
  $("node-category").textContent = !c ? "no category yet" : c.name ? `category ${c.id}, named ${c.name}` : `category ${c.id}, not named`;
  const question = view.questions.find((q) => q.environment === view.pinEnv && q.node === n.id);
  $("node-question").textContent = question ? "asked: " + question.reason : "";
  $("node-objects").replaceChildren(...(n.objects.length ? n.objects : [["no object seen", NaN]]).map(
    ([o, v]) => el("li", {}, Number.isNaN(v) ? o : `${o.replace(/_/g, " ")}: ${v.toFixed(2)}`)));
  const menu = $("path-to");
  const names = [...new Set(view.map.nodes.map((m) => m.name).filter((m) => m !== null))].sort();
  const targets = names.map((name) => [name, name]).concat((view.state ? view.state.clusters : []).map(
    (cl) => [String(cl.id), `category ${cl.id}` + (cl.name ? ` (${cl.name})` : "")]));
  if (JSON.stringify(targets) !== menu.dataset.shown) {  // rebuilt only when they change (an open menu stays open)
    const keep = menu.value;
    menu.replaceChildren(...targets.map(([value, text]) => el("option", {value}, text)));
    menu.dataset.shown = JSON.stringify(targets);
    if (targets.some(([value]) => value === keep)) menu.value = keep;
  }
  const p = view.path;
  $("path-result").textContent = p && p.env === view.env && p.from === n.id
    ? `${p.to}: ${p.length.toFixed(1)} m, ${p.nodes.length - 1} steps` : "";
}

// The legend and the label list are updated in place (elements are kept, their
// text is changed): live snapshots arrive 4 times a second, and rebuilding a
// button between a person's mouse-down and mouse-up would swallow the click.
const legendItems = new Map();  // cluster id -> its <li>

function legendItem(id) {
  let li = legendItems.get(id);
  if (li) return li;
  li = el("li", {"data-cluster": id});
  const button = el("button", {class: "link name-cluster", type: "button"});
  const actions = el("span", {class: "actions"});
  actions.append(button);
  li.append(el("span", {class: "swatch"}), el("span", {class: "title"}),
            el("span", {class: "count", title: "nodes in this map / in all maps"}), el("span", {class: "objs"}), actions);
  button.addEventListener("click", () => openNameForm(id));
  legendItems.set(id, li);
  return li;
}

function openNameForm(id) {
  const li = legendItems.get(id);
  const cluster = clusterById().get(id);
  if (!li || li.querySelector("form")) return;
  const form = el("form", {class: "row"});
  const input = el("input", {maxlength: 60, placeholder: "e.g. kitchen", "aria-label": "category name", required: ""});
  input.value = (cluster && cluster.name) || "";
  const cancel = el("button", {type: "button", title: "cancel"}, "\u00d7");
  form.append(input, el("button", {type: "submit"}, "Save"), cancel);
  const close = () => { form.remove(); li.querySelector(".actions").hidden = false; drawLegend(); };
  cancel.addEventListener("click", close);
  input.addEventListener("keydown", (event) => { if (event.key === "Escape") close(); });
  form.addEventListener("submit", safely(async (event) => {
    event.preventDefault();
    try {
      await api("POST", "/api/labels", {cluster: id, text: input.value});
    } finally {
      close();
    }
    await refresh();
  }));
  li.querySelector(".actions").hidden = true;
  li.append(form);
  input.focus();
}

function drawLegend() {
  const clusters = view.state ? view.state.clusters : [];
  const here = new Map();
  for (const n of (view.map ? view.map.nodes : [])) here.set(n.cluster, (here.get(n.cluster) || 0) + 1);
  $("cluster-count").textContent = clusters.length ? `(${clusters.length})` : "";
  const ids = new Set(clusters.map((c) => c.id));
  for (const id of [...legendItems.keys()]) if (!ids.has(id)) { legendItems.get(id).remove(); legendItems.delete(id); }
  for (const c of clusters) {
    const li = legendItem(c.id);
    const set = (selector, text) => { const e = li.querySelector(selector); if (e.textContent !== text) e.textContent = text; };
    li.querySelector(".swatch").style.background = c.color;
    set(".title", clusterTitle(c));
    li.querySelector(".title").classList.toggle("unnamed", !c.name);
    set(".count", `${here.get(c.id) || 0} here · ${c.nodes} in all`);
    set(".objs", objectsText(c.objects) || "no characteristic object");
    set(".name-cluster", c.name ? "rename" : "name it");
  }
  const list = $("legend");
  if (list.querySelector("form")) return;  // keep the order while a person types a name
  const sorted = [...clusters].sort((a, b) => (here.get(b.id) || 0) - (here.get(a.id) || 0) || b.nodes - a.nodes || a.id - b.id);
  const order = sorted.map((c) => legendItems.get(c.id));
  if (order.length !== list.children.length || order.some((li, k) => list.children[k] !== li)) list.replaceChildren(...order);
}

let labelsShown = "";
function drawLabels() {
  const labels = view.state ? view.state.labels : [];
  const key = JSON.stringify(labels.map((l) => [l.index, l.text, l.kind, l.environment, l.node, l.cluster, l.status]));
  if (key === labelsShown) return;  // unchanged: keep the buttons
  labelsShown = key;
  $("label-count").textContent = labels.length ? `(${labels.length})` : "";
  $("labels").replaceChildren(...labels.map((l) => {
    const where = l.kind === "place" ? `place ${l.environment} #${l.node}`
      : l.kind === "room" ? `room around ${l.environment} #${l.node}` : "category";
    const li = el("li", {class: l.status});
    const remove = el("button", {class: "link", type: "button", title: "remove this label"}, "remove");
    remove.addEventListener("click", safely(async () => {
      await api("DELETE", "/api/labels/" + l.index);
      await refresh();
    }));
    li.append(el("span", {class: "text"}, l.text),
              el("span", {class: "meta"}, `${where} → ` + (l.cluster === null ? "no category now"
                 : `category ${l.cluster}${l.status === "outvoted" ? " (outvoted)" : ""}`)),
              remove);
    return li;
  }));
}

function drawHeader() {
  const s = view.state;
  const select = $("env");
  const envs = s ? s.environments : [];
  if (select.options.length !== envs.length || envs.some((e, i) => select.options[i].value !== e)) {
    select.replaceChildren(...envs.map((e) => el("option", {value: e}, e + (e === s.current_environment ? " (robot)" : ""))));
  }
  if (view.env !== null) select.value = view.env;
  const nodes = view.map ? view.map.nodes.length : 0, edges = view.map ? view.map.edges.length : 0;
  $("status").textContent = `${nodes} nodes · ${edges} edges · ${s ? s.n_transitions : 0} transitions`;
}

function drawQuestions() {
  const list = $("questions");
  const key = JSON.stringify(view.questions.map((q) => [q.environment, q.node, q.reason]));
  if (key !== list.dataset.shown) {
    list.dataset.shown = key;
    list.replaceChildren(...view.questions.map((q) => {
      const li = el("li");
      const go = el("button", {class: "link", type: "button"}, `${q.environment} #${q.node}`);
      go.addEventListener("click", safely(async () => { view.asking = true; await pin(q); }));
      const seen = q.objects.length ? objectsText(q.objects) : "no object seen";
      li.append(go, el("span", {class: "meta"}, ` · ${seen} · ${q.reason}`));
      return li;
    }));
  }
  $("question-count").textContent = view.questions.length ? `(${view.questions.length})` : "";
  $("ask-start").hidden = !view.questions.length;
}

function drawAll() {
  drawHeader();
  drawMap();
  drawLegend();
  drawNodePanel();
  drawLabels();
  drawQuestions();
}

// ----------------------------------------------------------------------- data
async function loadMap(env) {
  const map = await api("GET", mapUrl(env));
  if (env === view.env) view.map = map;
}

// The questions follow the map as it grows: asked again after each change of the
// labels, and now and then while the robot maps.
let asked = 0;
async function loadQuestions() {
  asked = Date.now();
  view.questions = (await api("GET", "/api/suggestions?n=5")).questions;
}

// Show a question's place, pinned, with the name field ready.
async function pin(q) {
  if (view.env !== q.environment) {
    view.env = q.environment;
    view.follow = false;
    $("follow").checked = false;
    await loadMap(view.env);
  }
  select(q.environment, q.node);
  $("place-text").focus();
}

async function refresh() {
  view.state = await api("GET", "/api/state");
  await loadQuestions().catch(() => {});
  if (view.env === null || !view.state.environments.includes(view.env)) {
    view.env = view.state.current_environment || view.state.environments[0] || null;
  }
  if (view.env !== null) await loadMap(view.env);
  drawAll();
}

let fetching = false;
function onSnapshot(data) {
  if (data.version <= view.version) return;
  view.version = data.version;
  const {map, ...state} = data;
  view.state = state;
  // a selected place holds the map it is in: following resumes when it is let go
  if (view.follow && state.current_environment !== null && view.node === null) view.env = state.current_environment;
  if (Date.now() - asked > 5000) loadQuestions().then(drawQuestions).catch(() => {});
  if (map && map.environment === view.env) {
    view.map = map;
    if (view.node !== null && view.pinEnv === view.env && view.node >= map.nodes.length) unselect();
    drawAll();
  } else if (view.env !== null && !fetching) {  // another map: its categories may have changed too
    fetching = true;
    loadMap(view.env).then(drawAll).catch(() => {}).finally(() => { fetching = false; });
  }
}

function listen() {
  const source = new EventSource("/api/events");
  source.onmessage = (event) => onSnapshot(JSON.parse(event.data));
  source.onopen = () => $("status").classList.add("live");
  source.onerror = () => $("status").classList.remove("live");
}

// ---------------------------------------------------------------------- forms
$("env").addEventListener("change", safely(async () => {
  view.env = $("env").value;
  view.follow = view.env === (view.state && view.state.current_environment) && view.follow;
  $("follow").checked = view.follow;
  view.node = null;
  view.pinEnv = null;
  await loadMap(view.env);
  drawAll();
}));
$("follow").addEventListener("change", safely(async () => {
  view.follow = $("follow").checked;
  if (view.follow && view.state && view.state.current_environment) {
    view.env = view.state.current_environment;
    view.node = null;
    view.pinEnv = null;
    await loadMap(view.env);
    drawAll();
  }
}));
$("place-form").addEventListener("submit", safely(async (event) => {
  event.preventDefault();
  const env = view.pinEnv, node = view.node;  // the pinned place, whatever the map did meanwhile
  const body = {environment: env, node, text: $("place-text").value};
  if ($("place-room").checked) body.kind = "room";
  await api("POST", "/api/labels", body);
  $("place-text").value = "";
  $("place-room").checked = false;
  await refresh();
  const next = view.asking ? view.questions.find((q) => !(q.environment === env && q.node === node)) : null;
  if (next) await pin(next); else unselect();
}));
$("node-close").addEventListener("click", unselect);
$("ask-start").addEventListener("click", safely(async () => {
  if (!view.questions.length) return;
  view.asking = true;
  await pin(view.questions[0]);
}));
document.addEventListener("keydown", (event) => { if (event.key === "Escape" && view.node !== null) unselect(); });
$("path-form").addEventListener("submit", safely(async (event) => {
  event.preventDefault();
  const to = $("path-to").value, from = view.node, env = view.env;
  const url = "/api/path/" + env.split("/").map(encodeURIComponent).join("/") +
              `?from=${from}&to=${encodeURIComponent(to)}`;
  const result = await api("GET", url);
  const option = [...$("path-to").options].find((o) => o.value === to);
  view.path = {...result, env, from, to: option ? option.textContent : to};
  view.pinEnv = env;
  drawMap();
  drawNodePanel();
}));
window.addEventListener("resize", () => drawMap());

refresh().catch(() => {}).finally(listen);  // the stream retries by itself when the server is away
