// A job's page: live state from /api/jobs/{id}/events, then the result.
import { show } from "/static/viewer.js";

const $ = (id) => document.getElementById(id);
const jobId = window.location.pathname.split("/").filter(Boolean)[1];
const files = (name) => `/jobs/${jobId}/files/${name}`;
const num = (x, d = 3) => (x === null || x === undefined ? "-" : Number(x).toPrecision(d));
let shown = false;

function row(table, cells, head = false) {
  const tr = document.createElement("tr");
  for (const c of cells) {
    const td = document.createElement(head ? "th" : "td");
    if (c instanceof Node) td.appendChild(c); else td.textContent = c;
    tr.appendChild(td);
  }
  table.appendChild(tr);
}

function span(text, cls) { const s = document.createElement("span"); s.textContent = text; s.className = cls; return s; }

function update(job) {
  $("title").textContent = `Job ${job.id}: ${job.part_name}`;
  document.title = `gafd-cad: ${job.part_name} (${job.state})`;
  $("state").textContent = job.state + (job.position ? ` (${job.position} ahead in the queue)` : "");
  $("state").className = `state-${job.state}`;
  $("elapsed").textContent = job.seconds !== null ? `${Math.round(job.seconds)} s` : "";
  const p = job.progress || {};
  const running = job.state === "running" || job.state === "queued";
  $("stage").textContent = !running ? "" : p.stage || (job.state === "queued" ? "waiting for a free worker" : "starting");
  $("bar-box").hidden = !(running && p.total);
  if (p.total) { $("bar").max = p.total; $("bar").value = p.done; $("bar-label").textContent = `${p.label}: ${p.done}/${p.total}`; }
  $("cancel").hidden = !running;
  const ol = $("stages");
  ol.textContent = "";
  for (const [t, text] of p.stages || []) {
    const li = document.createElement("li");
    li.textContent = (t !== null ? `${Math.round(t)} s: ` : "") + text;
    ol.appendChild(li);
  }
  $("message").textContent = job.message || "";
  if (job.files && job.files.includes("run.png") && job.state !== "done") {
    $("part-picture").src = files("run.png"); $("part-picture").hidden = false;
  }
  if (job.state === "done" && !shown) { shown = true; result(job); }
}

async function result(job) {
  $("result").hidden = false;
  const s = job.summary;
  const t = $("summary");
  row(t, ["gripper", s.gripper || "-"]);
  row(t, ["grasp set", `${s.grasp_id} (${s.grasp_type}), epsilon ${num(s.epsilon)}, attempt ${s.attempts}`]);
  for (const f of s.fingers) row(t, [f.name, `${num(f.volume_mm3, 4)} mm³, ${num(f.mass_g)} g, ${num(f.length_mm)} mm long`]);
  row(t, ["clash check", span(s.clash, s.clash === "clear" ? "pass" : "fail")]);
  row(t, ["payload check", span(s.payload_ok ? `holds: needs ${num(s.required_force_n)} N of ${num(s.gripper_force_n)} N`
                                             : "the gripper cannot hold it", s.payload_ok ? "pass" : "fail")]);
  const verdict = s.verdict === "not run" ? "not run" : `${s.verdict}: ${s.successes}/${s.trials} picks held`;
  row(t, ["verification", span(verdict, s.verdict)]);
  for (const w of s.warnings || []) row(t, ["warning", w]);
  const dl = $("downloads");
  const wanted = [["finger_1.step", "finger 1 (STEP)"], ["finger_2.step", "finger 2 (STEP)"], ["finger_1.stl", "finger 1 (STL)"],
    ["finger_2.stl", "finger 2 (STL)"], ["assembly.step", "the assembly (STEP)"], ["params.yaml", "parameters (YAML)"],
    ["report.html", "the full report"], ["fingers.zip", "everything (zip)"]];
  for (const [name, label] of wanted) {
    if (!job.files.includes(name)) continue;
    const li = document.createElement("li"), a = document.createElement("a");
    a.href = files(name); a.textContent = label; a.dataset.file = name;
    if (name === "report.html") a.target = "_blank"; else a.download = "";
    li.appendChild(a); dl.appendChild(li);
  }
  $("verdict").textContent = verdict + (s.success_rate !== null && s.success_rate !== undefined ? ` (${Math.round(100 * s.success_rate)} %)` : "");
  $("verdict").className = s.verdict;
  if (job.files.includes("sim/trials.svg")) { $("trials-plot").src = files("sim/trials.svg"); $("trials-plot").hidden = false; }
  if (job.files.includes("sim/frame.png")) { $("frame").src = files("sim/frame.png"); $("frame").hidden = false; }
  ranking(job);
  if (job.files.includes("view.glb")) show($("view"), files("view.glb"));
  else $("view").textContent = "no 3D model for this result (see the pictures in the report)";
}

async function ranking(job) {
  const report = await (await fetch(files("report.json"))).json();
  const t = $("ranking");
  const top = (report.ranking && report.ranking.top) || [];
  const eps = Object.fromEntries((report.grasps || []).map((g) => [g.id, g]));
  row(t, ["grasp set", "epsilon", "epsilon rank", "robust rank", "P(force closure)", "epsilon p10", "designed"], true);
  const rows = top.length ? top : (report.grasps || []).map((g) => ({ id: g.id, epsilon_rank: g.rank }));
  for (const r of rows.slice(0, 10)) {
    row(t, [r.id, num(r.epsilon ?? (eps[r.id] || {}).epsilon), r.epsilon_rank ?? "-", r.robust_rank ?? "-", num(r.p_fc),
            num(r.epsilon_p10), r.id === job.summary.grasp_id ? "yes" : ""]);
  }
}

$("cancel").addEventListener("click", async () => {
  $("cancel").disabled = true;
  const r = await fetch(`/api/jobs/${jobId}/cancel`, { method: "POST" });
  if (!r.ok) $("message").textContent = (await r.json()).error;
});

const events = new EventSource(`/api/jobs/${jobId}/events`);
events.onmessage = (ev) => {
  const job = JSON.parse(ev.data);
  update(job);
  if (["done", "failed", "cancelled"].includes(job.state)) events.close();
};
events.onerror = async () => { // the stream ends after the final state; reconnects otherwise
  const r = await fetch(`/api/jobs/${jobId}`);
  if (r.ok) { const job = await r.json(); update(job); if (["done", "failed", "cancelled"].includes(job.state)) events.close(); }
};
