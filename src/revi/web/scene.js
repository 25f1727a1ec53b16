// The scene as the page holds it, for three.js to draw: scene.json, stage.json (what the
// server's renderer adds: control layouts by node index, shadow proxies) and each
// asset's glTF, fetched from `revi serve` with the session token (only its holder gets
// the scene's files). Imported lazily by app.js: a server without three.js installed
// (`make setup` installs it) still streams the video.

import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

async function fetchJson(name, headers) {
  const response = await fetch(`/scene/${name}`, { headers });
  if (!response.ok) throw new Error(`${name}: HTTP ${response.status}`);
  return response.json();
}

/** {spec, stage, assets: {id: {gltf, joints, morphs}}}: every asset scene.json names. */
export async function loadScene(token) {
  const headers = token ? { Authorization: `Bearer ${token}` } : {};
  const spec = await fetchJson("scene.json", headers);
  const stage = await fetchJson("stage.json", headers);
  const loader = new GLTFLoader().setRequestHeader(headers);
  const assets = {};
  for (const entry of spec.assets) {
    const gltf = await loader.loadAsync(`/scene/${entry.source}`);
    assets[entry.id] = { gltf, ...describe(gltf.scene) };
  }
  return { spec, stage, assets };
}

/** What the page poses: the skins' joint counts and the morph targets' counts. */
function describe(root) {
  const joints = [];
  let morphs = 0;
  root.traverse((node) => {
    if (node instanceof THREE.SkinnedMesh) joints.push(node.skeleton.bones.length);
    if (node.morphTargetInfluences) morphs = Math.max(morphs, node.morphTargetInfluences.length);
  });
  return { joints, morphs };
}
