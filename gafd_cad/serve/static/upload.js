// The upload page: the choices from /api/options, the form posted to /api/jobs.
"use strict";
const $ = (id) => document.getElementById(id);

function fill(select, values, chosen) {
  for (const v of values) {
    const o = document.createElement("option");
    o.value = v; o.textContent = v; if (v === chosen) o.selected = true;
    select.appendChild(o);
  }
}

async function init() {
  const opts = await (await fetch("/api/options")).json();
  const g = $("gripper");
  for (const t of opts.grippers) {
    const o = document.createElement("option");
    o.value = t.name; o.textContent = `${t.title} (${t.name})`;
    if (t.name === opts.default_gripper) o.selected = true;
    g.appendChild(o);
  }
  const up = document.createElement("option");
  up.value = "upload"; up.textContent = "my own gripper file (YAML)"; g.appendChild(up);
  const figures = () => {
    const t = opts.grippers.find((x) => x.name === g.value);
    $("gripper-upload").hidden = g.value !== "upload";
    $("gripper-figures").textContent = t ? `stroke ${t.stroke_per_jaw_mm} mm a jaw, grip ${t.grip_force_n[0]}` +
      `-${t.grip_force_n[1]} N, payload ${t.max_payload_kg} kg, fingers up to ${t.max_finger_length_mm} mm` : "";
  };
  g.addEventListener("change", figures); figures();
  fill($("part_material"), opts.materials, opts.default_part_material);
  fill($("finger_material"), opts.materials, null);
  fill($("grasp"), opts.grasps, "auto");
  fill($("approach"), opts.approaches, "above");
  fill($("rest"), opts.rests, "model");
  $("trials").value = opts.default_trials;
  const lim = opts.limits;
  $("limits").textContent = `up to ${lim.max_upload_mb} MB` + (lim.max_faces ? `, ${lim.max_faces} faces` : "") +
    `; a design may take up to ${Math.round(lim.job_timeout_s / 60)} min`;
}

$("upload").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  $("error").textContent = "";
  $("start").disabled = true;
  $("start").textContent = "Checking the part...";
  try {
    const data = new FormData($("upload"));
    data.set("verify", $("verify").checked ? "on" : "off");
    data.set("fixture", $("fixture").checked ? "on" : "off");
    const r = await fetch("/api/jobs", { method: "POST", body: data });
    const body = await r.json().catch(() => ({ error: `the server answered ${r.status}` }));
    if (!r.ok) throw new Error(body.error || `the server answered ${r.status}`);
    window.location.href = body.url;
  } catch (e) {
    $("error").textContent = e.message;
    $("start").disabled = false;
    $("start").textContent = "Start the design";
  }
});

init().catch((e) => { $("error").textContent = `cannot load the choices: ${e.message}`; });
