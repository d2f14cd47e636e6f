// The 3D view of a result: view.glb (metres, z up) in three.js with orbit controls.
// window.gafdView says what it loaded: {loaded, meshes, triangles, error}.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

export function show(el, url) {
  window.gafdView = { loaded: false, meshes: 0, triangles: 0, error: "" };
  let renderer;
  try {
    renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  } catch (e) {
    window.gafdView.error = "WebGL is not available in this browser: " + e.message;
    el.textContent = window.gafdView.error;
    return Promise.resolve(window.gafdView);
  }
  const w = el.clientWidth || 800, h = el.clientHeight || 520;
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(w, h);
  el.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xe9edf2);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(35, w / h, 0.0005, 50);
  camera.up.set(0, 0, 1);
  const controls = new OrbitControls(camera, renderer.domElement);
  const draw = () => { sun.position.copy(camera.position); renderer.render(scene, camera); };
  controls.addEventListener("change", draw);
  window.gafdView.scene = scene;
  return new Promise((resolve) => {
    new GLTFLoader().load(url, (gltf) => {
      const root = gltf.scene;
      root.rotation.x = Math.PI / 2; // glTF is y up; the assembly is z up
      scene.add(root);
      root.updateMatrixWorld(true);
      root.traverse((o) => {
        if (o.isMesh) {
          window.gafdView.meshes += 1;
          const idx = o.geometry.index;
          window.gafdView.triangles += idx ? idx.count / 3 : o.geometry.attributes.position.count / 3;
          o.material.side = THREE.DoubleSide;
          if (/^(jaw_|housing)/.test(o.name || o.parent.name)) { // see-through: the fingers stay in sight
            o.material.transparent = true; o.material.opacity = 0.35; o.material.depthWrite = false;
          }
        }
      });
      // framed on the part and the fingers: the housing, much larger, is seen in part
      const box = new THREE.Box3(), all = new THREE.Box3().setFromObject(root);
      root.traverse((o) => { if (o.isMesh && /^(workpiece|finger_)/.test(o.name || o.parent.name)) box.expandByObject(o); });
      if (box.isEmpty()) box.copy(all);
      const centre = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
      // seen across the closing axis (finger 1 to finger 2), a little from above and from finger 2's side
      const f1 = new THREE.Box3(), f2 = new THREE.Box3();
      root.traverse((o) => { if (o.isMesh) { const n = o.name || o.parent.name;
        if (n.startsWith("finger_1")) f1.expandByObject(o); if (n.startsWith("finger_2")) f2.expandByObject(o); } });
      const z = new THREE.Vector3(0, 0, 1);
      let closing = f1.isEmpty() || f2.isEmpty() ? new THREE.Vector3(1, 0, 0)
        : f2.getCenter(new THREE.Vector3()).sub(f1.getCenter(new THREE.Vector3())).normalize();
      let across = new THREE.Vector3().crossVectors(closing, z);
      if (across.lengthSq() < 1e-6) across.set(0, -1, 0);
      const dir = across.normalize().add(closing.multiplyScalar(0.45)).add(z.multiplyScalar(0.4)).normalize();
      camera.position.copy(centre).add(dir.multiplyScalar(size * 2.6));
      camera.near = size / 1000; camera.far = all.getSize(new THREE.Vector3()).length() * 20 + size * 20; camera.updateProjectionMatrix();
      controls.target.copy(centre); controls.update();
      draw();
      window.gafdView.loaded = true;
      resolve(window.gafdView);
    }, undefined, (err) => {
      window.gafdView.error = "the 3D model could not be loaded: " + (err.message || err);
      el.textContent = window.gafdView.error;
      resolve(window.gafdView);
    });
  });
}
