// The scene as three.js draws it in the page, set up to look as the server's renderer
// (pygfx) draws it: the same placements, camera lens, lights (pygfx's physical units are
// three.js's: a point light without decay), ambient term or environment map, sky, and
// shadows (the sun's orthographic map over the characters' play area; each character
// casts from its shadow proxy, a box per joint, as on the server). Its inputs are
// scene.json, the glTF files and stage.json (revi.stream.page.stage_of), all fetched
// with the session token.
//
// Each frame the page sets the view from the frame's state stream (`show`), poses every
// asset (`pose` from decoded control weights, `poseClip` from the asset's own animation
// where the page draws the full scene as the reference), then draws what it is told to
// (`draw`: the assets drawn, and those that only cast their shadows here).

import * as THREE from "three";

const SHADOW_MAP = 1024; // texels, as pygfx's default
const SHADOW_DEPTH = 60; // the sun's shadow camera spans this far either side of it
const SHADOW_BIAS = -0.002; // three.js subtracts what pygfx's bias of 0.002 adds
const JOINT_WIDTH = 7;
const CALIBRATION_DRAWS = 15; // a control node's numbers: quaternion x, y, z, w, translation

function srgb([r, g, b]) {
  return new THREE.Color().setRGB(r, g, b, THREE.SRGBColorSpace);
}

/** The server's environment map (stage.json's `environment`: six faces of RGBA sRGB
 * bytes, +X, -X, +Y, -Y, +Z, -Z, rows from the top) as a cube texture whose mip chain
 * averages the bytes as they are, as pygfx's does (decoded from sRGB after the lookup). */
function environmentMap({ size, faces }) {
  const bytes = Uint8Array.from(atob(faces), (c) => c.charCodeAt(0));
  const face = 4 * size * size;
  const images = [0, 1, 2, 3, 4, 5].map((i) => new THREE.DataTexture(bytes.subarray(i * face, (i + 1) * face), size, size));
  const cube = new THREE.CubeTexture(images);
  cube.colorSpace = THREE.NoColorSpace;
  cube.generateMipmaps = true;
  cube.minFilter = THREE.LinearMipmapLinearFilter;
  cube.magFilter = THREE.LinearFilter;
  cube.needsUpdate = true;
  return cube;
}

// Image-based lighting as pygfx's shader does it (wgsl/light_pbr.wgsl), in place of
// three.js's prefiltered map (PMREM), whose irradiance came out about 5 levels bluer on
// the walls: the irradiance is the map's last mip level in the normal's direction (a
// face's average), the radiance the mip level the roughness picks in the reflection's,
// bent towards the normal by roughness squared; both look up with x negated and decode
// sRGB after the lookup. `maxMip` is pygfx's: floor(log2(size)) + 1, one past the last.
const IBL_UNIFORMS = `
uniform samplerCube reviEnv;
uniform float reviEnvMaxMip;
uniform float reviEnvIntensity;
float reviEnvMip( float level ) {
  float sigma = PI * level * level / ( 1.0 + level );
  return clamp( reviEnvMaxMip + log2( sigma ), 0.0, reviEnvMaxMip );
}
vec3 reviEnvSample( vec3 worldDir, float level ) {
  vec3 c = textureLod( reviEnv, vec3( - worldDir.x, worldDir.yz ), level ).rgb;
  return sRGBTransferEOTF( vec4( c, 1.0 ) ).rgb * reviEnvIntensity;
}`;
const IBL_LIGHT = `
#if defined( RE_IndirectSpecular )
{
  vec3 reviNormal = inverseTransformDirection( geometryNormal, viewMatrix );
  iblIrradiance += PI * reviEnvSample( reviNormal, reviEnvMip( 1.0 ) );
  vec3 reviReflect = reflect( - geometryViewDir, geometryNormal );
  reviReflect = normalize( mix( reviReflect, geometryNormal, material.roughness * material.roughness ) );
  radiance += reviEnvSample( inverseTransformDirection( reviReflect, viewMatrix ), reviEnvMip( material.roughness ) );
}
#endif`;

/** `material` (a glTF one: standard or physical) lit by `cube` as pygfx lights it. */
function litByEnvironment(material, cube, size, intensity) {
  if (!material.isMeshStandardMaterial) return;
  material.onBeforeCompile = (shader) => {
    shader.uniforms.reviEnv = { value: cube };
    shader.uniforms.reviEnvMaxMip = { value: Math.floor(Math.log2(size)) + 1 };
    shader.uniforms.reviEnvIntensity = { value: intensity };
    shader.fragmentShader = shader.fragmentShader
      .replace("#include <common>", `#include <common>${IBL_UNIFORMS}`)
      .replace("#include <lights_fragment_maps>", `#include <lights_fragment_maps>${IBL_LIGHT}`);
  };
  material.customProgramCacheKey = () => "revi-ibl";
  material.needsUpdate = true;
}

/** scale, a turn about +Y, then a translation (revi.scene.scene.placement_matrix). */
function placementMatrix(p = {}) {
  const [x, y, z] = p.translation ?? [0, 0, 0];
  const s = p.scale ?? 1;
  const turn = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), THREE.MathUtils.degToRad(p.yaw_degrees ?? 0));
  return new THREE.Matrix4().compose(new THREE.Vector3(x, y, z), turn, new THREE.Vector3(s, s, s));
}

/** glTF node index -> the Object3D GLTFLoader made of it (names are not kept as they
 * are: `mixamorig:Hips` becomes `mixamorigHips`). */
function nodeObjects(gltf) {
  const byIndex = new Map();
  gltf.scene.traverse((object) => {
    const found = gltf.parser.associations.get(object);
    if (found && found.nodes !== undefined) byIndex.set(found.nodes, object);
  });
  return byIndex;
}

/** The meshes a node's morph weights drive: the node itself, or the primitives of its
 * mesh (GLTFLoader groups a mesh of several primitives). */
function nodeMeshes(gltf, object) {
  if (object.isMesh) return [object];
  return object.children.filter((c) => c.isMesh && gltf.parser.associations.get(c)?.nodes === undefined);
}

/** A character's shadow proxy: its boxes, each a child of its joint, in the shadow map
 * only (it writes no colour and no depth in the view). */
function proxyMeshes(proxy, nodes, triangles) {
  const material = new THREE.MeshBasicMaterial({ colorWrite: false, depthWrite: false });
  return proxy.joints.map((joint, b) => {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.Float32BufferAttribute(proxy.corners[b].flat(), 3));
    geometry.setIndex(triangles.flat());
    const box = new THREE.Mesh(geometry, material);
    box.castShadow = true;
    box.frustumCulled = false;
    nodes.get(joint).add(box);
    return box;
  });
}

class StagedAsset {
  constructor(entry, gltf, description, triangles, shadowOnly) {
    this.entry = entry;
    this.gltf = gltf;
    this.group = new THREE.Group();
    this.group.matrixAutoUpdate = false;
    this.group.matrix.copy(placementMatrix(entry.placement));
    this.group.add(gltf.scene);
    this.nodes = nodeObjects(gltf);
    this.controls = description.nodes.map((n) => this.nodes.get(n));
    this.morphs = description.morph_nodes.map((n) => nodeMeshes(gltf, this.nodes.get(n)));
    this.meshes = [];
    gltf.scene.traverse((o) => o.isMesh && this.meshes.push(o));
    for (const mesh of this.meshes) {
      mesh.receiveShadow = true;
      mesh.frustumCulled = false; // posed by the page: its bounds are the rest pose's
    }
    this.proxy = description.proxy ? proxyMeshes(description.proxy, this.nodes, triangles) : null;
    // Without a proxy the asset casts with its own meshes; where it is not drawn, with a
    // twin of each that writes nothing in the view (pygfx's shadow-only twin).
    this.twins = [];
    if (!this.proxy) {
      for (const mesh of this.meshes) {
        const twin = mesh.clone(false);
        twin.material = shadowOnly;
        twin.castShadow = true;
        mesh.parent.add(twin);
        this.twins.push([mesh, twin]);
      }
    }
    this.mixer = null;
    this.clip = null;
  }

  /** Control weights `w` (the layout's order) onto the nodes and morph targets. */
  pose(w) {
    const joints = this.controls.length;
    if (w.length < JOINT_WIDTH * joints) throw new Error(`${this.entry.id}: ${w.length} weights for ${joints} nodes`);
    this.controls.forEach((node, k) => {
      const at = JOINT_WIDTH * k;
      node.quaternion.set(w[at], w[at + 1], w[at + 2], w[at + 3]).normalize();
      node.position.set(w[at + 4], w[at + 5], w[at + 6]);
    });
    let at = JOINT_WIDTH * joints;
    for (const meshes of this.morphs) {
      const count = meshes[0].morphTargetInfluences.length;
      for (const mesh of meshes) {
        for (let t = 0; t < count; t++) mesh.morphTargetInfluences[t] = w[at + t];
      }
      at += count;
    }
    if (at !== w.length) throw new Error(`${this.entry.id}: ${w.length} weights, the layout has ${at}`);
  }

  /** The asset's own animation at `frame` (revi.scene.scene.Scene.weights: the clip's
   * time offset and speed, looping over its span), only on what its layout controls. */
  poseClip(frame, fps) {
    const which = this.entry.animation ?? null;
    if (which === null || !this.gltf.animations.length) return;
    if (this.clip === null) this.clip = this.controlledClip(which);
    const { start, span } = this.clip;
    let t = (this.entry.time_offset ?? 0) + ((this.entry.speed ?? 1) * frame) / fps;
    if (span > 0) t = start + (((t % span) + span) % span);
    this.mixer.setTime(t);
  }

  controlledClip(which) {
    const named = this.gltf.parser.json.animations.map((a) => a.name);
    const index = typeof which === "number" ? which : named.indexOf(which);
    const source = this.gltf.animations[index];
    if (!source) throw new Error(`${this.entry.id}: no animation ${which}`);
    const name = (o) => o.name || o.uuid;
    const allowed = new Set();
    for (const node of this.controls) allowed.add(`${name(node)}.quaternion`).add(`${name(node)}.position`);
    for (const meshes of this.morphs) meshes.forEach((m) => allowed.add(`${name(m)}.morphTargetInfluences`));
    const tracks = source.tracks.filter((t) => allowed.has(t.name));
    const start = Math.min(...tracks.map((t) => t.times[0]));
    const end = Math.max(...tracks.map((t) => t.times[t.times.length - 1]));
    const clip = new THREE.AnimationClip(source.name, end, tracks);
    this.mixer = new THREE.AnimationMixer(this.gltf.scene);
    this.mixer.clipAction(clip).play();
    return { clip, start, span: end - start };
  }

  /** Drawn, or only casting its shadow (`casts`), or neither. An undrawn mesh goes to a
   * layer the camera does not see (visibility would hide its child nodes' meshes too). */
  show(drawn, casts) {
    for (const mesh of this.meshes) mesh.layers.set(drawn ? 0 : 1);
    if (this.proxy) {
      for (const box of this.proxy) box.visible = casts;
      for (const mesh of this.meshes) mesh.castShadow = false;
    } else {
      for (const [mesh, twin] of this.twins) {
        mesh.castShadow = false;
        twin.visible = casts;
        twin.morphTargetInfluences = mesh.morphTargetInfluences;
      }
    }
  }
}

/** A full-screen quad that lays the video over the canvas, through the map. */
function makeComposer({ width, height }) {
  const texture = (data, format) => {
    const t = new THREE.DataTexture(data, width, height, format, THREE.UnsignedByteType);
    t.minFilter = t.magFilter = THREE.NearestFilter;
    t.unpackAlignment = 1;
    t.needsUpdate = true;
    return t;
  };
  const video = texture(new Uint8Array(4 * width * height), THREE.RGBAFormat);
  const map = texture(new Uint8Array(width * height), THREE.RedFormat);
  const material = new THREE.ShaderMaterial({
    uniforms: { video: { value: video }, map: { value: map }, masked: { value: false } },
    vertexShader: "varying vec2 at; void main() { at = vec2(uv.x, 1.0 - uv.y); gl_Position = vec4(position.xy, 0.0, 1.0); }",
    fragmentShader: `uniform sampler2D video; uniform sampler2D map; uniform bool masked; varying vec2 at;
      void main() {
        if (masked && texture2D(map, at).r < 0.5 / 255.0) discard;
        gl_FragColor = vec4(texture2D(video, at).rgb, 1.0);
      }`,
    depthTest: false,
    depthWrite: false,
  });
  const scene = new THREE.Scene();
  const quad = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), material);
  quad.frustumCulled = false;
  scene.add(quad);
  return { scene, camera: new THREE.OrthographicCamera(), video, map, material };
}

export class Stage {
  /** `loaded`: loadScene's {spec, assets: {id: {gltf}}, stage}; the view's size. */
  constructor(loaded, width, height, canvas) {
    const { spec, stage } = loaded;
    this.spec = spec;
    this.scene = new THREE.Scene();
    const env = spec.environment ?? {};
    this.sky = srgb(env.sky_color ?? [0.62, 0.72, 0.85]);
    this.scene.background = this.sky;
    // The map's irradiance and reflections replace the ambient term, as on the server.
    const cube = stage.environment ? environmentMap(stage.environment) : null;
    if (!cube) {
      this.scene.add(new THREE.AmbientLight(srgb(env.ambient_color ?? [1, 1, 1]), env.ambient_intensity ?? 0.6));
    }
    this.lights = (spec.lights ?? [{ id: "sun" }]).map((light) => this.light(light, stage.shadow_extent));
    const camera = spec.camera ?? {};
    this.camera = new THREE.PerspectiveCamera(camera.fov_degrees ?? 50, width / height, camera.near ?? 0.05, camera.far ?? 200);
    const shadowOnly = new THREE.MeshBasicMaterial({ colorWrite: false, depthWrite: false });
    this.assets = {};
    for (const entry of spec.assets) {
      const asset = new StagedAsset(entry, loaded.assets[entry.id].gltf, stage.assets[entry.id], stage.box_triangles, shadowOnly);
      if (cube) for (const mesh of asset.meshes) litByEnvironment(mesh.material, cube, stage.environment.size, env.ibl_intensity ?? 1);
      this.assets[entry.id] = asset;
      this.scene.add(asset.group);
    }
    this.canvas = canvas;
    this.size = { width, height };
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.setSize(width, height, false);
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    this.warmUp();
  }

  /** Every program the page will draw with, compiled now (a first draw that compiles
   * took 8x the page's full render, and it was the first interval's client time), and
   * the page's full render timed: the median of `CALIBRATION_DRAWS` (`fullMs`). */
  warmUp() {
    const all = new Set(Object.keys(this.assets));
    this.draw(all, new Set(), "clear");
    const { width, height } = this.size;
    this.overlay(new Uint8Array(4 * width * height), new Uint8Array(width * height));
    this.overlay(new Uint8Array(4 * width * height));
    const times = [];
    for (let i = 0; i <= CALIBRATION_DRAWS; i++) times.push(this.draw(all, all, "sky"));
    times.shift(); // the first compiled
    times.sort((a, b) => a - b);
    this.fullMs = times[Math.floor(times.length / 2)];
  }

  light(light, extent) {
    const color = srgb(light.color ?? [1, 1, 1]);
    const intensity = light.intensity ?? 2;
    const object = (light.kind ?? "directional") === "directional" ? new THREE.DirectionalLight(color, intensity) : new THREE.PointLight(color, intensity, 0, 0);
    object.castShadow = light.casts_shadows ?? true;
    object.shadow.mapSize.set(SHADOW_MAP, SHADOW_MAP);
    object.shadow.bias = SHADOW_BIAS;
    if (object.isDirectionalLight) {
      const cam = object.shadow.camera;
      [cam.left, cam.right, cam.top, cam.bottom] = [-extent / 2, extent / 2, extent / 2, -extent / 2];
      [cam.near, cam.far] = [-SHADOW_DEPTH, SHADOW_DEPTH];
      cam.updateProjectionMatrix();
    }
    this.scene.add(object);
    return object;
  }

  /** The frame's view from its state stream (weights.js stateFromVector). */
  show(state) {
    this.camera.position.fromArray(state.position);
    this.camera.quaternion.fromArray(state.quaternion);
    this.lights.forEach((object, i) => {
      const [x, y, z, intensity] = state.lights[i];
      object.position.set(x, y, z);
      object.intensity = intensity;
    });
  }

  /** Every asset posed from its own animation at `frame` (the page's full render). */
  poseClip(frame) {
    for (const asset of Object.values(this.assets)) asset.poseClip(frame, this.spec.fps);
  }

  /** Draw the assets in `drawn` and cast the shadows of those in `casters`, over
   * `backdrop`: "sky" (the scene's), "clear" (transparent) or "kept" (what the canvas
   * holds: the server's video, from `overlay`). Returns the milliseconds it took. */
  draw(drawn, casters, backdrop = "sky") {
    const started = performance.now();
    for (const [id, asset] of Object.entries(this.assets)) asset.show(drawn.has(id), casters.has(id));
    this.scene.background = backdrop === "sky" ? this.sky : null;
    this.renderer.setClearColor(0x000000, 0);
    this.renderer.autoClear = backdrop !== "kept";
    if (backdrop === "kept") this.renderer.clearDepth();
    this.renderer.render(this.scene, this.camera);
    this.renderer.autoClear = true;
    this.renderer.getContext().finish();
    return performance.now() - started;
  }

  /** The server's video (RGBA bytes, top row first) onto the canvas: everywhere, or
   * where the exact map (h*w bytes, 1: the video shows) says. The bytes go through as
   * they are: no colour conversion, so the video's pixels are the server's. */
  overlay(video, map = null) {
    if (!this.composer) this.composer = makeComposer(this.size);
    const c = this.composer;
    c.video.image.data.set(video);
    c.video.needsUpdate = true;
    c.material.uniforms.masked.value = map !== null;
    if (map !== null) {
      c.map.image.data.set(map);
      c.map.needsUpdate = true;
    }
    this.renderer.autoClear = false;
    this.renderer.render(c.scene, c.camera);
    this.renderer.autoClear = true;
  }
}

/** A camera orbiting `target`: its position and rotation (x, y, z, w) at `radius`
 * metres, `azimuth` about +Y from +Z and `elevation` above the horizon (radians),
 * looking at the target. */
export function orbitView(target, { radius, azimuth, elevation }) {
  const [tx, ty, tz] = target;
  const position = new THREE.Vector3(
    tx + radius * Math.cos(elevation) * Math.sin(azimuth),
    ty + radius * Math.sin(elevation),
    tz + radius * Math.cos(elevation) * Math.cos(azimuth),
  );
  const look = new THREE.Matrix4().lookAt(position, new THREE.Vector3(tx, ty, tz), new THREE.Vector3(0, 1, 0));
  const quaternion = new THREE.Quaternion().setFromRotationMatrix(look);
  return { position: position.toArray(), quaternion: quaternion.toArray() };
}

/** The orbit (radius, azimuth, elevation) a camera at `position` has about `target`. */
export function orbitOf(position, target) {
  const [dx, dy, dz] = position.map((p, i) => p - target[i]);
  const radius = Math.max(Math.hypot(dx, dy, dz), 1e-3);
  return { radius, azimuth: Math.atan2(dx, dz), elevation: Math.asin(dy / radius) };
}
