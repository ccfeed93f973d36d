// Loads a glb with three.js's GLTFLoader in headless Chromium, plays its animation with an
// AnimationMixer and prints the morph weights at the asked times as JSON; renders one frame
// to a PNG. node check.mjs GLB TIMES(comma list) SCREENSHOT.png SHOT_TIME
import { chromium } from "playwright-core";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { fileURLToPath } from "node:url";

const [glb, timesArg, shot, shotTime] = process.argv.slice(2);
const here = path.dirname(fileURLToPath(import.meta.url));
const three = path.join(here, "node_modules", "three");
const page_html = `<!doctype html><html><body style="margin:0;background:#fff">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
window.check = async (times, shotTime) => {
  const gltf = await new GLTFLoader().loadAsync("/anim.glb");
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isMesh && o.morphTargetDictionary) meshes.push(o); });
  const m = meshes[0];
  const names = Object.keys(m.morphTargetDictionary).sort((a, b) => m.morphTargetDictionary[a] - m.morphTargetDictionary[b]);
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const clips = gltf.animations;
  let action = null;
  if (clips.length) {  // played once and held at the end, as a timeline does (a loop wraps t = duration to 0)
    action = mixer.clipAction(clips[0]);
    action.setLoop(THREE.LoopOnce, 1);
    action.clampWhenFinished = true;
    action.play();
  }
  const at = {};
  for (const t of times) {
    if (action) action.reset().play();  // a finished LoopOnce action stays off until reset
    mixer.setTime(t);
    at[t] = Object.fromEntries(names.map((n) => [n, m.morphTargetInfluences[m.morphTargetDictionary[n]]]));
  }
  // Each target's largest vertex displacement over every primitive (scene units: metres), as
  // three.js holds it (glTF targets are relative; sparse accessors already expanded).
  const maxDisplacement = {};
  for (const mesh of meshes) {
    const morphs = mesh.geometry.morphAttributes.position || [];
    for (const [n, i] of Object.entries(mesh.morphTargetDictionary)) {
      const a = morphs[i];
      if (!a) continue;
      let best = maxDisplacement[n] || 0;
      for (let k = 0; k < a.count; ++k) best = Math.max(best, Math.hypot(a.getX(k), a.getY(k), a.getZ(k)));
      maxDisplacement[n] = best;
    }
  }
  // The materials three.js made (linear colours), with the triangles each draws.
  const materials = {};
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const n = o.geometry.index ? o.geometry.index.count / 3 : o.geometry.attributes.position.count / 3;
    const c = o.material.color;
    materials[o.material.name] = { color: [c.r, c.g, c.b], opacity: o.material.opacity, transparent: o.material.transparent,
                                   triangles: (materials[o.material.name]?.triangles || 0) + n };
  });
  const report = { meshes: meshes.length, names, materials, maxDisplacement, clips: clips.map((c) => ({ name: c.name, duration: c.duration, tracks: c.tracks.length })), at };
  // A picture of the face at shotTime: front view, soft light.
  try {
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setSize(640, 640);
    renderer.setClearColor(0xffffff);
    document.body.appendChild(renderer.domElement);
    const scene = new THREE.Scene();
    scene.add(gltf.scene);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x666666, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(0.3, 0.4, 1);
    scene.add(sun);
    const box = new THREE.Box3().setFromObject(gltf.scene);
    const c = box.getCenter(new THREE.Vector3()), s = box.getSize(new THREE.Vector3());
    const cam = new THREE.PerspectiveCamera(25, 1, 0.01, 100);
    cam.position.set(c.x, c.y + 0.05 * s.y, c.z + 2.6 * s.y);
    cam.lookAt(c.x, c.y + 0.05 * s.y, c.z);
    if (action) action.reset().play();
    mixer.setTime(shotTime);
    renderer.render(scene, cam);
    report.rendered = true;
  } catch (e) {
    report.rendered = false;
    report.renderError = String(e);
  }
  return report;
};
window.ready = true;
</script></body></html>`;

const userDir = fs.mkdtempSync(path.join(os.tmpdir(), "mien-chromium-"));
const ctx = await chromium.launchPersistentContext(userDir, {
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
  viewport: { width: 640, height: 640 },
});
try {
  const page = await ctx.newPage();
  page.on("pageerror", (e) => console.error("page error:", e.message));
  await page.route("http://mien.test/**", async (route) => {
    const url = new URL(route.request().url());
    if (url.pathname === "/") return route.fulfill({ body: page_html, contentType: "text/html" });
    if (url.pathname === "/anim.glb") return route.fulfill({ body: fs.readFileSync(glb), contentType: "model/gltf-binary" });
    if (url.pathname.startsWith("/three/")) {
      const file = path.join(three, url.pathname.slice("/three/".length));
      if (fs.existsSync(file)) return route.fulfill({ body: fs.readFileSync(file), contentType: "text/javascript" });
    }
    return route.fulfill({ status: 404, body: "not found" });
  });
  await page.goto("http://mien.test/");
  await page.waitForFunction(() => window.ready === true, null, { timeout: 30000 });
  const times = timesArg.split(",").map(Number);
  const report = await page.evaluate(([t, s]) => window.check(t, s), [times, Number(shotTime)]);
  if (report.rendered && shot) await page.locator("canvas").screenshot({ path: shot });
  console.log(JSON.stringify(report));
} finally {
  await ctx.close();
  fs.rmSync(userDir, { recursive: true, force: true });
}
