// evobt view: runs, trees and episodes. Every text from a run folder goes into the page
// through textContent or an attribute, never as markup.
"use strict";

const EMBEDDED = window.EVOBT_DATA || null; // set by `evobt report --html`: the pages, no server
const STATUS_NAMES = ["SUCCESS", "FAILURE", "RUNNING"];
const main = document.getElementById("main");
let pageTimers = [];
let pagePlots = [];

// ----- small helpers -----

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (name === "class") node.className = value;
    else if (name === "text") node.textContent = value;
    else if (name.startsWith("on")) node.addEventListener(name.slice(2), value);
    else node.setAttribute(name, value === true ? "" : String(value));
  }
  for (const child of children.flat()) {
    if (child === null || child === undefined || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

// The children that are there: DOM's append and replaceChildren would show a null as "null".
function present(...children) {
  return children.filter((child) => child !== null && child !== undefined && child !== false);
}

function svg(tag, attrs) {
  const node = document.createElementNS("http://www.w3.org/2000/svg", tag);
  for (const [name, value] of Object.entries(attrs || {})) node.setAttribute(name, String(value));
  return node;
}

// A page's name in a report: its path and its query's values, as `evobt report --html` writes them.
function embeddedKey(url) {
  const parsed = new URL(url, "http://report/");
  const values = [...parsed.searchParams.entries()].filter(([name]) => name !== "since");
  return parsed.pathname + (values.length ? "?" + values.map(([name, value]) => `${name}=${value}`).join("&") : "");
}

async function getJSON(url) {
  if (EMBEDDED) {
    const key = embeddedKey(url);
    if (key in EMBEDDED.pages) return EMBEDDED.pages[key];
    throw new Error("this page is not in the report (episodes and other folders need `evobt view`)");
  }
  const reply = await fetch(url, { cache: "no-store" });
  const data = await reply.json();
  if (!reply.ok) throw new Error(data.error || reply.statusText);
  return data;
}

async function postBytes(url, bytes) {
  const reply = await fetch(url, { method: "POST", body: bytes });
  const data = await reply.json();
  if (!reply.ok) throw new Error(data.error || reply.statusText);
  return data;
}

function number(value, digits) {
  if (value === null || value === undefined || Number.isNaN(value)) return "";
  return typeof value === "number" ? value.toLocaleString("en-US", { maximumFractionDigits: digits }) : String(value);
}

function compact(value) {
  const size = Math.abs(value);
  if (size >= 1e6) return `${+(value / 1e6).toFixed(2)}M`;
  if (size >= 1e4) return `${+(value / 1e3).toFixed(1)}k`;
  return number(value);
}

function seconds(value) {
  if (value === null || value === undefined) return "";
  if (value < 90) return `${value.toFixed(1)} s`;
  if (value < 5400) return `${(value / 60).toFixed(1)} min`;
  return `${(value / 3600).toFixed(1)} h`;
}

function success(row) {
  if (row.success === undefined || row.success === null) return "";
  const ci = row.success_ci95 ? ` [${row.success_ci95[0].toFixed(3)}, ${row.success_ci95[1].toFixed(3)}]` : "";
  return row.success.toFixed(3) + ci;
}

function runLink(path, text) {
  return el("a", { href: "#/run?" + new URLSearchParams({ path }), text: text || path });
}

function showError(where, error) {
  where.append(el("div", { class: "error", text: String(error.message || error) }));
}

function clearPage() {
  pageTimers.forEach(clearInterval);
  pageTimers = [];
  pagePlots.forEach((plot) => plot.destroy());
  pagePlots = [];
  main.replaceChildren();
}

// ----- trees -----

const NODE_H = 30, ROW_H = 66, GAP = 14;

function labelWidth(label) {
  return Math.max(34, label.length * 7.3 + 20);
}

// Nodes come in prefix order with their parent's index: children follow their parent.
function drawTree(box, nodes, options) {
  const folded = new Set();
  const kids = nodes.map(() => []);
  nodes.forEach((node, index) => { if (node.parent >= 0) kids[node.parent].push(index); });
  const depth = nodes.map(() => 0);
  nodes.forEach((node, index) => { if (node.parent >= 0) depth[index] = depth[node.parent] + 1; });
  let statuses = new Map();

  function hiddenBelow() {
    const hidden = new Array(nodes.length).fill(false);
    nodes.forEach((node, index) => {
      if (node.parent >= 0 && (hidden[node.parent] || folded.has(node.parent))) hidden[index] = true;
    });
    return hidden;
  }

  function render() {
    const hidden = hiddenBelow();
    const width = nodes.map((node) => labelWidth(node.label));
    const span = width.slice();
    for (let index = nodes.length - 1; index >= 0; index--) {
      const shown = folded.has(index) ? [] : kids[index];
      if (shown.length) {
        const sum = shown.reduce((total, kid) => total + span[kid], 0) + GAP * (shown.length - 1);
        span[index] = Math.max(width[index], sum);
      }
    }
    const left = new Array(nodes.length).fill(0);
    const centre = new Array(nodes.length).fill(0);
    let maxDepth = 0;
    nodes.forEach((node, index) => {
      if (hidden[index]) return;
      centre[index] = left[index] + span[index] / 2;
      maxDepth = Math.max(maxDepth, depth[index]);
      const shown = folded.has(index) ? [] : kids[index];
      const sum = shown.reduce((total, kid) => total + span[kid], 0) + GAP * (shown.length - 1);
      let start = left[index] + (span[index] - sum) / 2;
      for (const kid of shown) { left[kid] = start; start += span[kid] + GAP; }
    });
    const total = nodes.length ? span[0] : 0;
    const fullWidth = total + 20, fullHeight = (maxDepth + 1) * ROW_H + 10;
    // A wide tree is drawn smaller to fit the box, down to 55 %; beyond that the box scrolls.
    const scale = Math.min(1, Math.max(0.55, (box.clientWidth || fullWidth) / fullWidth));
    const picture = svg("svg", { class: "tree", width: fullWidth * scale, height: fullHeight * scale,
                                 viewBox: `0 0 ${fullWidth} ${fullHeight}`,
                                 "data-nodes": nodes.filter((_, index) => !hidden[index]).length });
    const y = (index) => 10 + depth[index] * ROW_H + NODE_H / 2;
    const x = (index) => 10 + centre[index];
    nodes.forEach((node, index) => {
      if (hidden[index] || node.parent < 0) return;
      const parent = node.parent;
      const midY = (y(parent) + NODE_H / 2 + y(index) - NODE_H / 2) / 2;
      picture.append(svg("path", { class: "edge", d: `M${x(parent)},${y(parent) + NODE_H / 2} V${midY} H${x(index)} V${y(index) - NODE_H / 2}` }));
    });
    nodes.forEach((node, index) => {
      if (hidden[index]) return;
      const control = kids[index].length > 0 || node.kind === "sequence" || node.kind === "fallback";
      const status = statuses.get(index);
      const group = svg("g", { class: `node ${node.kind}${control ? " control" : ""}${status ? " " + status : ""}`,
                               "data-index": index, "data-status": status || "" });
      if (node.leaf !== undefined) group.setAttribute("data-leaf", node.leaf);
      const w = width[index];
      if (node.kind === "condition") {
        group.append(svg("ellipse", { cx: x(index), cy: y(index), rx: w / 2, ry: NODE_H / 2 }));
      } else {
        group.append(svg("rect", { x: x(index) - w / 2, y: y(index) - NODE_H / 2, width: w, height: NODE_H, rx: 4 }));
      }
      const text = svg("text", { x: x(index), y: y(index) });
      text.textContent = node.label;
      group.append(text);
      const title = svg("title", {});
      title.textContent = `${node.kind}: ${node.label}${status ? " — " + status : ""}`;
      group.append(title);
      if (folded.has(index)) {
        const more = svg("text", { class: "folded", x: x(index), y: y(index) + NODE_H / 2 + 10 });
        more.textContent = `+${countBelow(index)} folded`;
        group.append(more);
      }
      if (control && kids[index].length) {
        group.addEventListener("click", () => {
          if (folded.has(index)) folded.delete(index); else folded.add(index);
          render();
        });
      }
      picture.append(group);
    });
    const scrolled = box.firstChild !== null;
    box.replaceChildren(picture);
    if (!scrolled && nodes.length) box.scrollLeft = Math.max(0, x(0) * scale - box.clientWidth / 2);
  }

  function countBelow(index) {
    let count = 0;
    const pending = [...kids[index]];
    while (pending.length) { const next = pending.pop(); count++; pending.push(...kids[next]); }
    return count;
  }

  render();
  return {
    nodes, kids,
    setStatuses(map) { statuses = map; render(); },
    unfoldAll() { folded.clear(); render(); },
  };
}

// The statuses of a tick from the leaves that ran: a control node returns at its first
// child that is RUNNING or decides it (FAILURE for a Sequence, SUCCESS for a Fallback).
function tickStatuses(nodes, kids, leaves) {
  const byLeaf = new Map(leaves.map(([position, status]) => [position, status]));
  const statuses = new Map();
  for (let index = nodes.length - 1; index >= 0; index--) {
    const node = nodes[index];
    if (node.leaf !== undefined) {
      if (byLeaf.has(node.leaf)) statuses.set(index, byLeaf.get(node.leaf));
      continue;
    }
    const decisive = node.kind === "sequence" ? "FAILURE" : "SUCCESS";
    const exhausted = node.kind === "sequence" ? "SUCCESS" : "FAILURE";
    let result = exhausted;
    for (const kid of kids[index]) {
      const status = statuses.get(kid);
      if (status === undefined) { result = undefined; break; }
      if (status === "RUNNING" || status === decisive) { result = status; break; }
    }
    if (result !== undefined) statuses.set(index, result);
  }
  return statuses;
}

// ----- curves -----

function joinCurves(curves) {
  const xs = [...new Set(curves.flatMap((curve) => curve.x))].sort((a, b) => a - b);
  const where = new Map(xs.map((value, index) => [value, index]));
  const series = curves.map((curve) => {
    const column = new Array(xs.length).fill(null);
    curve.x.forEach((value, index) => { column[where.get(value)] = curve.y[index]; });
    return column;
  });
  return [xs, ...series];
}

const COLOURS = ["#2f6db5", "#b5652f", "#2e9e44", "#8e44ad", "#d33b30", "#16a2b8", "#7f8c8d", "#c0a000"];

function plotCurves(box, curves, options) {
  const data = joinCurves(curves);
  const generations = options.generations || null;
  const plot = new uPlot({
    width: Math.max(360, box.clientWidth || 600), height: options.height || 300,
    scales: { x: { time: false } },
    axes: [{ label: "episodes", values: (u, ticks) => ticks.map(compact) }, { label: options.yLabel || "fitness" }],
    series: [
      { label: "episodes", value: (u, value, series, index) => {
          if (value === null || value === undefined) return "—";
          const generation = generations && index !== null && index !== undefined ? generations.get(value) : undefined;
          return number(value) + (generation !== undefined ? ` (generation ${generation})` : "");
        } },
      ...curves.map((curve, index) => ({ label: curve.label, stroke: COLOURS[index % COLOURS.length], width: 1.6,
                                          spanGaps: true, points: { show: false } })),
    ],
  }, data, box);
  plot.evobtCurves = curves;
  pagePlots.push(plot);
  return plot;
}

// ----- pages -----

async function runsView() {
  const section = el("section", {}, el("h1", { text: "Runs" }));
  main.append(section);
  let data;
  try { data = await getJSON("/api/runs"); } catch (error) { showError(section, error); return; }
  const columns = [
    ["path", "run"], ["task", "task"], ["faults", "level"], ["search", "search"], ["seed", "seed"],
    ["status", "status"], ["success", "success [95 %]"], ["fitness", "fitness"], ["episodes", "episodes"],
    ["wall_s", "wall time"],
  ];
  const filter = el("input", { type: "text", placeholder: "filter: any text of a row", id: "run-filter", size: 40 });
  const table = el("table", { id: "runs" });
  const head = el("tr", {}, columns.map(([key, text]) => el("th", { "data-key": key, text })));
  const body = el("tbody");
  table.append(el("thead", {}, head), body);
  let sortKey = "path", sortDown = false;
  function cells(row) {
    return [
      el("td", {}, runLink(row.path)), el("td", { text: row.task || "" }), el("td", { text: row.faults || "" }),
      el("td", { text: row.search || "" }), el("td", { class: "num", text: row.seed ?? "" }),
      el("td", { class: row.status === "learning" ? "live" : "", text: row.status || "" }),
      el("td", { class: "num", text: success(row) }), el("td", { class: "num", text: number(row.fitness, 3) }),
      el("td", { class: "num", text: number(row.episodes) }), el("td", { class: "num", text: seconds(row.wall_s) }),
    ];
  }
  function fill() {
    const words = filter.value.toLowerCase().trim();
    const rows = data.runs.filter((row) => !words || JSON.stringify(row).toLowerCase().includes(words));
    rows.sort((a, b) => {
      const x = a[sortKey], y = b[sortKey];
      const order = (x ?? -Infinity) < (y ?? -Infinity) ? -1 : (x ?? -Infinity) > (y ?? -Infinity) ? 1 : 0;
      return sortDown ? -order : order;
    });
    body.replaceChildren(...rows.map((row) => {
      const line = el("tr", { "data-path": row.path }, cells(row));
      if (row.notice) line.append(el("td", { class: "notice", text: row.notice }));
      return line;
    }));
    head.querySelectorAll("th").forEach((th) => {
      th.className = th.dataset.key === sortKey ? (sortDown ? "sorted-down" : "sorted-up") : "";
    });
  }
  head.addEventListener("click", (event) => {
    const key = event.target.dataset && event.target.dataset.key;
    if (!key) return;
    if (key === sortKey) sortDown = !sortDown; else { sortKey = key; sortDown = false; }
    fill();
  });
  filter.addEventListener("input", fill);
  section.append(el("p", { class: "muted", text: `${data.runs.length} run folders` }), filter, table);
  fill();
  if (data.experiments.length) {
    main.append(el("section", {}, el("h2", { text: "Experiments" }),
      el("ul", {}, data.experiments.map((path) => el("li", {}, el("a", {
        href: "#/experiment?" + new URLSearchParams({ path }), text: path })))) ));
  }
}

function keyValues(object) {
  return el("table", { class: "keys" }, Object.entries(object || {}).map(([key, value]) =>
    el("tr", {}, el("th", { text: key }), el("td", { text: typeof value === "object" ? JSON.stringify(value) : String(value) }))));
}

async function runView(params) {
  const path = params.get("path") || "";
  const top = el("section", {}, el("h1", { text: path }));
  main.append(top);
  let page;
  try { page = await getJSON("/api/run?" + new URLSearchParams({ path })); } catch (error) { showError(top, error); return; }
  const summary = el("p", { id: "run-summary" });
  const notices = el("div");
  top.append(summary, notices);
  const curveBox = el("div", { id: "curve" });
  const overlay = el("input", { type: "text", placeholder: "another run's path, to overlay", size: 40 });
  const overlayButton = el("button", { text: "overlay" });
  const curveSection = el("section", {}, el("h2", { text: "Learning curve" }),
    el("p", { class: "legend-note", text: "Drag to zoom, double-click to zoom out; the legend shows the point under the cursor." }),
    curveBox, EMBEDDED ? null : el("p", {}, overlay, " ", overlayButton));
  const treeBox = el("div", { class: "tree-box", id: "best-tree" });
  const treeText = el("pre", { id: "best-tree-text" });
  const treeSection = el("section", {}, el("h2", { text: "Best tree" }),
    el("p", { class: "legend-note", text: "Click a Sequence (→) or Fallback (?) to fold or unfold it." }), treeBox, treeText,
    EMBEDDED ? null : el("p", {}, el("a", { id: "replay-link", href: "#/episode?" + new URLSearchParams({ run: path }), text: "Replay an episode of this tree" })));
  const historyList = el("ol", { class: "history", id: "history" });
  const historySection = el("section", {}, el("h2", { text: "Best trees over the generations" }), historyList);
  const filesSection = el("section", {}, el("h2", { text: "final.json, config.toml, meta.json" }));
  const media = el("section", {}, el("h2", { text: "Pictures" }));
  main.append(el("div", { class: "grid" }, curveSection, treeSection), el("div", { class: "grid" }, historySection, filesSection), media);

  let rows = 0, curve = { generation: [], episodes: [], best_fitness: [], mean_fitness: [] };
  let plot = null, treeView = null, shownTree = null;
  const overlays = [];

  function curves() {
    const x = curve.episodes;
    return [{ label: "best", x, y: curve.best_fitness }, { label: "population mean", x, y: curve.mean_fitness }, ...overlays];
  }
  function redrawCurve() {
    const generations = new Map(curve.episodes.map((value, index) => [value, curve.generation[index]]));
    if (plot) { plot.destroy(); pagePlots = pagePlots.filter((p) => p !== plot); }
    plot = plotCurves(curveBox, curves(), { generations });
    curveBox.dataset.points = String(curve.episodes.length);
  }
  function showTree(text, nodes) {
    if (text === shownTree) return;
    shownTree = text;
    treeView = drawTree(treeBox, nodes);
    treeText.textContent = text;
  }
  function update(next) {
    for (const name of Object.keys(curve)) curve[name] = curve[name].concat(next.curve[name] || []);
    rows = next.rows;
    const s = next.summary;
    summary.replaceChildren(
      el("span", { class: next.live ? "live" : "", text: next.live ? "learning now" : (s.status || "") }),
      ` · ${s.task || ""} · ${s.faults || ""} · ${s.search || ""} · seed ${s.seed ?? ""} · `,
      el("span", { id: "run-success", text: s.success !== undefined ? `success ${success(s)}` : "no final result yet" }),
      ` · fitness ${number(s.fitness, 3)} · ${number(next.live && rows ? curve.episodes[curve.episodes.length - 1] : s.episodes)} episodes` +
      ` · generation ${rows ? curve.generation[curve.generation.length - 1] : ""} · ${seconds(s.wall_s)}`);
    if (next.live) {
      const budget = next.config && next.config.episode_budget;
      const spent = rows ? curve.episodes[curve.episodes.length - 1] : 0;
      summary.append(el("div", { id: "run-progress", class: "muted", text: rows
        ? `evolving: generation ${curve.generation[curve.generation.length - 1]} of at most ${number(next.config.generations)}` +
          (budget ? `, ${number(spent)} of at most ${number(budget)} episodes (${(100 * spent / budget).toFixed(1)} %)` : "")
        : "starting: stepping stones or generation 0 (the curve starts with generation 0)" }));
    }
    notices.replaceChildren(...(next.notices || []).map((text) => el("div", { class: "notice", text })),
      ...(s.notice ? [el("div", { class: "notice", text: s.notice })] : []));
    redrawCurve();
    if (next.tree) showTree(next.tree.text, next.tree.nodes);
    else if (!shownTree) treeBox.replaceChildren(el("p", { class: "muted", text: "no best tree yet" }));
    historyList.replaceChildren(...next.history.map((entry) => {
      const item = el("li", { "data-generation": entry.generation },
        el("span", { class: "muted", text: `generation ${entry.generation}, ${number(entry.episodes)} ep: ` }), entry.tree);
      item.addEventListener("click", () => {
        historyList.querySelectorAll("li").forEach((li) => li.classList.remove("chosen"));
        item.classList.add("chosen");
        try { showTree(entry.tree, treeNodesFromText(entry.tree)); } catch (error) { showError(historySection, error); }
      });
      return item;
    }));
    filesSection.replaceChildren(el("h2", { text: "final.json, config.toml, meta.json" }),
      next.final ? keyValues(next.final) : el("p", { class: "muted", text: "no final.json yet" }),
      el("h2", { text: "config.toml" }), el("pre", { id: "config-text", text: next.config_text || "" }),
      el("h2", { text: "meta.json" }), keyValues(next.meta));
    media.replaceChildren(el("h2", { text: "Pictures" }),
      ...next.films.map((name) => el("div", { class: "films" }, el("p", { text: name }), el("img", { src: fileUrl(path, name), alt: name }))),
      ...next.pictures.map((name) => el("div", { class: "pictures" }, el("p", { text: name }), el("img", { src: fileUrl(path, name), alt: name }))));
  }
  update(page);
  if (page.live && !EMBEDDED) {
    pageTimers.push(setInterval(async () => {
      try {
        const next = await getJSON("/api/run?" + new URLSearchParams({ path, since: rows }));
        update(next);
        if (!next.live) pageTimers.forEach(clearInterval);
      } catch (error) { /* a file being replaced: try again at the next beat */ }
    }, 1000));
  }
  overlayButton.addEventListener("click", async () => {
    try {
      const other = await getJSON("/api/run?" + new URLSearchParams({ path: overlay.value.trim() }));
      overlays.push({ label: `best, ${overlay.value.trim()}`, x: other.curve.episodes, y: other.curve.best_fitness });
      redrawCurve();
    } catch (error) { showError(curveSection, error); }
  });
}

function fileUrl(folder, name) {
  if (EMBEDDED) return EMBEDDED.files[(folder === "." ? "" : folder + "/") + name] || "";
  return "files/" + (folder === "." ? "" : folder.split("/").map(encodeURIComponent).join("/") + "/") + encodeURIComponent(name);
}

function treeNodesFromText(text) {
  const nodes = [];
  const stack = [];
  let leaves = 0;
  for (const token of text.trim().split(/\s+/)) {
    if (token === ")") { if (!stack.length) throw new Error("not a well-formed tree"); stack.pop(); continue; }
    const parent = stack.length ? stack[stack.length - 1] : -1;
    if (token === "s(" || token === "f(") {
      nodes.push({ parent, kind: token === "s(" ? "sequence" : "fallback", label: token === "s(" ? "→" : "?" });
      stack.push(nodes.length - 1);
    } else {
      nodes.push({ parent, kind: token.endsWith("?") ? "condition" : "action", label: token, leaf: leaves++ });
    }
  }
  if (stack.length || !nodes.length) throw new Error("not a well-formed tree");
  return nodes;
}

// A slider over steps (ticks of a trace, or transitions of a BT.CPP log), and a play button.
function stepper(count, onStep, describe) {
  const slider = el("input", { type: "range", min: 0, max: Math.max(0, count - 1), value: 0, id: "tick-slider" });
  const label = el("span", { id: "tick-label" });
  const play = el("button", { id: "tick-play", text: "play" });
  const speed = el("select", { id: "tick-speed" }, [10, 20, 50].map((rate) => el("option", { value: rate, text: `${rate} per s` })));
  let timer = null;
  function go(step) {
    slider.value = String(step);
    label.textContent = describe(step);
    onStep(step);
  }
  slider.addEventListener("input", () => go(Number(slider.value)));
  play.addEventListener("click", () => {
    if (timer) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
    play.textContent = "pause";
    timer = setInterval(() => {
      const next = Number(slider.value) + 1;
      if (next >= count) { clearInterval(timer); timer = null; play.textContent = "play"; return; }
      go(next);
    }, 1000 / Number(speed.value));
    pageTimers.push(timer);
  });
  return { element: el("div", { class: "ticks" }, play, speed, slider, label), go };
}

async function episodeView(params) {
  const section = el("section", {}, el("h1", { text: "An episode, tick by tick" }));
  main.append(section);
  if (EMBEDDED) { section.append(el("p", { class: "notice", text: "Episodes are played by `evobt view`; this report holds none." })); return; }
  const run = params.get("run") || "";
  const treeInput = el("textarea", { id: "episode-tree", placeholder: "a tree in text form, such as: s( a? b )" }, params.get("tree") || "");
  const task = el("input", { type: "text", id: "episode-task", value: params.get("task") || "", placeholder: run ? "the run's task" : "pickplace" });
  const scenario = el("input", { type: "number", id: "episode-scenario", min: 1, max: 3, value: params.get("scenario") || "" });
  const faults = el("input", { type: "text", id: "episode-faults", value: params.get("faults") || "", placeholder: "the task's default" });
  const seed = el("input", { type: "number", id: "episode-seed", min: 0, value: params.get("seed") || "0" });
  const episode = el("input", { type: "number", id: "episode-number", min: 0, value: params.get("episode") || "0" });
  const button = el("button", { id: "episode-play", text: "play the episode" });
  section.append(...present(run ? el("p", {}, "The best tree of ", runLink(run), " (or paste another).") : null), treeInput,
    el("p", {}, el("label", {}, "task ", task), el("label", {}, "scenario ", scenario), el("label", {}, "level ", faults),
      el("label", {}, "seed ", seed), el("label", {}, "episode ", episode), button));
  const out = el("div");
  main.append(out);
  async function play() {
    out.replaceChildren();
    const query = { seed: seed.value || "0", episode: episode.value || "0" };
    if (treeInput.value.trim()) query.tree = treeInput.value.trim();
    if (run) query.run = run;
    if (task.value.trim()) query.task = task.value.trim();
    if (scenario.value) query.scenario = scenario.value;
    if (faults.value.trim()) query.faults = faults.value.trim();
    let trace;
    try { trace = await getJSON("/api/trace?" + new URLSearchParams(query)); } catch (error) { showError(out, error); return; }
    if (!treeInput.value.trim()) treeInput.value = trace.tree.text;
    showTrace(out, trace);
  }
  button.addEventListener("click", play);
  if (run || params.get("tree")) await play();
}

function showTrace(out, trace) {
  const head = el("section", {}, el("h2", { text: trace.setting }),
    el("p", { id: "trace-outcome" }, `seed ${trace.seed}, episode ${trace.episode}: `,
      el("strong", { text: trace.completed ? "completed" : "not completed" }),
      trace.fitness !== null ? `, fitness ${number(trace.fitness, 3)}` : ""),
    ...trace.warnings.map((text) => el("div", { class: "notice", text })));
  out.append(head);
  trace.plays.forEach((play, playIndex) => {
    const section = el("section", { class: "play", "data-play": playIndex }, el("h2", { text: play.title || `play ${playIndex + 1}` }));
    const treeBox = el("div", { class: "tree-box" });
    const info = el("div", { class: "tick-info" });
    const view = drawTree(treeBox, trace.tree.nodes);
    const ticks = play.ticks;
    const leafNames = new Map(trace.tree.nodes.filter((n) => n.leaf !== undefined).map((n) => [n.leaf, n.label]));
    const steps = stepper(ticks.length, (step) => {
      const tick = ticks[step];
      view.setStatuses(tickStatuses(view.nodes, view.kids, tick.leaves));
      info.replaceChildren(...present(
        el("p", {}, `tick ${tick.number}: root `, el("span", { class: "status-" + tick.root, id: "tick-root", text: tick.root }),
          tick.clock !== null && tick.clock !== undefined ? `, time ${number(tick.clock, 2)} s` : ""),
        el("ul", { id: "tick-leaves" }, tick.leaves.map(([position, status]) =>
          el("li", { "data-leaf": position }, `${leafNames.get(position)} `, el("span", { class: "status-" + status, text: status })))),
        tick.changes.length ? el("p", {}, el("strong", { text: trace.world_note || "changes" })) : null,
        el("ul", { id: "tick-changes" }, tick.changes.map(([name, before, after]) => el("li", { text: `${name}: ${before} → ${after}` }))),
        tick.events.length ? el("ul", {}, tick.events.map((text) => el("li", { class: "muted", text }))) : null));
    }, (step) => `tick ${ticks[step] ? ticks[step].number : 0} of ${ticks.length}`);
    section.append(steps.element, el("div", { class: "grid" }, treeBox, info),
      el("p", { class: "muted", text: `ended: ${play.ending}${play.cut ? " (ticks shown cut)" : ""}; goal ${play.goal ? "holds" : "does not hold"}` }));
    out.append(section);
    if (ticks.length) steps.go(0);
  });
}

function openView() {
  const section = el("section", {}, el("h1", { text: "Open a BehaviorTree.CPP tree (.xml) or log (.btlog)" }));
  main.append(section);
  if (EMBEDDED) { section.append(el("p", { class: "notice", text: "Files are read by `evobt view`." })); return; }
  const input = el("input", { type: "file", id: "open-file", accept: ".xml,.btlog" });
  const out = el("div", { id: "open-out" });
  section.append(el("p", { class: "muted", text: "A FileLogger2 log, as `evobt trace -o FILE.btlog` writes and BT.CPP robots record, replays transition by transition." }), input);
  main.append(out);
  input.addEventListener("change", async () => {
    out.replaceChildren();
    const file = input.files[0];
    if (!file) return;
    const kind = file.name.endsWith(".btlog") ? "btlog" : "xml";
    let data;
    try { data = await postBytes("/api/open/" + kind, await file.arrayBuffer()); } catch (error) { showError(out, error); return; }
    showLog(out, file.name, data);
  });
}

function showLog(out, name, data) {
  const section = el("section", {}, el("h2", { text: name }));
  const treeBox = el("div", { class: "tree-box" });
  const view = drawTree(treeBox, data.tree.nodes);
  out.append(section);
  if (!data.transitions) { section.append(treeBox); return; }
  const transitions = data.transitions;
  const info = el("p", { id: "transition-info" });
  const steps = stepper(transitions.length, (step) => {
    const statuses = new Map();
    for (let index = 0; index <= step; index++) {
      const [, node, status] = transitions[index];
      if (STATUS_NAMES.includes(status)) statuses.set(node, status); else statuses.delete(node);
    }
    view.setStatuses(statuses);
    const [time, node, status] = transitions[step];
    info.replaceChildren(`${time.toFixed(6)} s: ${data.tree.nodes[node].label} → `, el("span", { class: "status-" + status, text: status }));
  }, (step) => `transition ${step + 1} of ${transitions.length}`);
  section.append(steps.element, info, treeBox);
  if (transitions.length) steps.go(0);
}

function markdown(text) {
  // Headings, tables, lists and paragraphs, as text nodes: enough for a report.md.
  const box = el("div", { class: "md" });
  const lines = text.split("\n");
  let index = 0;
  while (index < lines.length) {
    const line = lines[index];
    if (line.startsWith("#")) {
      const level = Math.min(4, line.match(/^#+/)[0].length + 1);
      box.append(el("h" + level, { text: line.replace(/^#+\s*/, "") }));
      index++;
    } else if (line.trim().startsWith("|")) {
      const rows = [];
      while (index < lines.length && lines[index].trim().startsWith("|")) rows.push(lines[index++]);
      const cells = (row) => row.trim().replace(/^\||\|$/g, "").split("|").map((cell) => cell.trim());
      const table = el("table", { class: "claims" });
      rows.forEach((row, rowIndex) => {
        if (/^\s*\|?\s*:?-{3,}/.test(row)) return;
        table.append(el("tr", {}, cells(row).map((cell) => el(rowIndex === 0 ? "th" : "td", { text: cell.replace(/\*\*/g, "") }))));
      });
      box.append(table);
    } else if (/^\s*[-*] /.test(line)) {
      const list = el("ul");
      while (index < lines.length && /^\s*[-*] /.test(lines[index])) list.append(el("li", { text: lines[index++].replace(/^\s*[-*] /, "") }));
      box.append(list);
    } else if (line.trim() === "" || line.startsWith("![")) {
      index++;
    } else {
      const paragraph = [];
      while (index < lines.length && lines[index].trim() !== "" && !lines[index].startsWith("#") && !lines[index].trim().startsWith("|")) paragraph.push(lines[index++]);
      box.append(el("p", { text: paragraph.join(" ") }));
    }
  }
  return box;
}

async function experimentView(params) {
  const path = params.get("path") || "";
  const section = el("section", {}, el("h1", { text: `Experiment ${path}` }));
  main.append(section);
  let page;
  try { page = await getJSON("/api/experiment?" + new URLSearchParams({ path })); } catch (error) { showError(section, error); return; }
  page.notices.forEach((text) => section.append(el("div", { class: "notice", text })));
  const curveBox = el("div", { id: "experiment-curve" });
  main.append(el("section", {}, el("h2", { text: "Best fitness against episodes, mean of each condition's runs" }), curveBox));
  const curves = Object.entries(page.curves).map(([condition, curve]) => ({ label: condition, x: curve.episodes, y: curve.best_fitness }));
  if (curves.length) plotCurves(curveBox, curves, {});
  if (page.report) main.append(el("section", { id: "report" }, el("h2", { text: "Report" }), markdown(page.report)));
  for (const [condition, rows] of Object.entries(page.conditions)) {
    main.append(el("section", {}, el("h2", { text: condition }),
      el("table", { class: "condition-runs" }, rows.map((row) => el("tr", {}, el("td", {}, runLink(row.path)), el("td", { text: row.status || "" }),
        el("td", { class: "num", text: success(row) }), el("td", { class: "num", text: number(row.fitness, 3) }),
        el("td", { class: "num", text: seconds(row.wall_s) }), row.notice ? el("td", { class: "notice", text: row.notice }) : null)))));
  }
  if (page.figures.length) {
    main.append(el("section", {}, el("h2", { text: "Figures" }),
      ...page.figures.map((name) => el("div", { class: "pictures" }, el("p", { text: name }), el("img", { src: fileUrl(path, name), alt: name })))));
  }
}

// ----- routing -----

async function route() {
  clearPage();
  const hash = location.hash.replace(/^#/, "") || "/";
  const cut = hash.indexOf("?");
  const where = cut < 0 ? hash : hash.slice(0, cut);
  const query = cut < 0 ? "" : hash.slice(cut + 1);
  const params = new URLSearchParams(query || "");
  document.body.dataset.page = where;
  document.body.dataset.ready = "";
  try {
    if (where === "/run") await runView(params);
    else if (where === "/episode") await episodeView(params);
    else if (where === "/open") openView();
    else if (where === "/experiment") await experimentView(params);
    else await runsView();
  } catch (error) {
    showError(main, error);
  }
  document.body.dataset.ready = "yes";
}

Object.defineProperty(window, "evobtPlots", { get: () => pagePlots }); // for tests and the console
window.addEventListener("hashchange", route);
route();
