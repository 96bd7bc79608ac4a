// Evaluates glTF poses with three.js (GLTFLoader, its keyframe interpolants and Object3D
// matrices): an implementation independent of marrow's, for marrow's conformance tests.
//
//   cd tools/reference && npm install && node three_pose.mjs MODEL OUT.json [MAX_VERTICES]
//
// For every clip it samples a few times (before the first key, at keys, between keys, at and
// after the end; every key of short clips) and writes every node's world matrix and the world
// positions of up to MAX_VERTICES (default 64) evenly spaced vertices of every mesh primitive.
// Positions are morphed first (three's Mesh.getVertexPosition: base + Σ influence × relative
// delta, the influences from three's interpolants of the clip's `weights` tracks, else the
// mesh's or node's default weights as GLTFLoader set them), then placed. Skinned positions
// follow glTF §3.7.3: sum of weight × joint world × inverse bind matrix, the mesh node's own
// transform ignored (three.js itself applies it, so skinning is done here from three's bones).
// In a model with morph targets every mesh entry also carries `weights`, its primitive's current
// influences. Rotation keys are normalised before sampling (three.js uses them as stored): a
// rotation is a unit quaternion, and glTF files store keys rounded off unit length.
import { readFileSync, writeFileSync } from 'node:fs';
import { basename } from 'node:path';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const [model, outPath, maxVerticesArg] = process.argv.slice(2);
if (!model || !outPath) {
  console.error('usage: node three_pose.mjs MODEL OUT.json [MAX_VERTICES]');
  process.exit(2);
}
const maxVertices = Number(maxVerticesArg ?? 64);

// Reads .glb or .gltf into one self-contained JSON glTF without images (three.js needs a DOM to
// decode them, and poses do not depend on them).
function selfContained(path) {
  const bytes = readFileSync(path);
  let json;
  let bin = null;
  if (bytes.subarray(0, 4).toString('latin1') === 'glTF') {
    let at = 12;
    while (at < bytes.length) {
      const len = bytes.readUInt32LE(at);
      const type = bytes.readUInt32LE(at + 4);
      const data = bytes.subarray(at + 8, at + 8 + len);
      if (type === 0x4e4f534a) json = JSON.parse(data.toString('utf8'));
      if (type === 0x004e4942) bin = data;
      at += 8 + len;
    }
  } else {
    json = JSON.parse(bytes.toString('utf8'));
  }
  const dir = path.substring(0, path.lastIndexOf('/') + 1);
  for (const buffer of json.buffers ?? []) {
    if (buffer.uri === undefined) {
      buffer.uri = 'data:application/octet-stream;base64,' + Buffer.from(bin).toString('base64');
    } else if (!buffer.uri.startsWith('data:')) {
      buffer.uri = 'data:application/octet-stream;base64,' + readFileSync(dir + decodeURIComponent(buffer.uri)).toString('base64');
    }
  }
  delete json.images;
  delete json.textures;
  delete json.samplers;
  for (const m of json.materials ?? []) {
    delete m.normalTexture;
    delete m.occlusionTexture;
    delete m.emissiveTexture;
    delete m.extensions;
    if (m.pbrMetallicRoughness) {
      delete m.pbrMetallicRoughness.baseColorTexture;
      delete m.pbrMetallicRoughness.metallicRoughnessTexture;
    }
  }
  return json;
}

// The loader reports progress with a DOM event class Node.js lacks.
globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) {
    super(type);
    Object.assign(this, init);
  }
};

const json = selfContained(model);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(JSON.stringify(json), '', resolve, reject));
const scene = gltf.scene;

// Key values only: CUBICSPLINE tracks store [in-tangent, value, out-tangent] per key, and the
// tangents are not rotations.
for (const clip of gltf.animations) {
  for (const track of clip.tracks) {
    if (!(track instanceof THREE.QuaternionKeyframeTrack)) continue;
    const perKey = track.values.length / track.times.length;
    const q = new THREE.Quaternion();
    for (let at = perKey === 12 ? 4 : 0; at < track.values.length; at += perKey) {
      q.fromArray(track.values, at).normalize().toArray(track.values, at);
    }
  }
}

// glTF node index -> Object3D, and (node, primitive) -> Mesh.
const nodeObject = new Map();
const primitives = [];
scene.traverse((object) => {
  const a = gltf.parser.associations.get(object);
  if (a && a.nodes !== undefined) nodeObject.set(a.nodes, object);
});
scene.traverse((object) => {
  if (!object.isMesh) return;
  const a = gltf.parser.associations.get(object) ?? {};
  let node = a.nodes;
  if (node === undefined) node = gltf.parser.associations.get(object.parent)?.nodes;
  primitives.push({ node, primitive: a.primitives ?? 0, mesh: object });
});
primitives.sort((x, y) => x.node - y.node || x.primitive - y.primitive);

const rest = new Map();
for (const [i, o] of nodeObject) rest.set(i, [o.position.clone(), o.quaternion.clone(), o.scale.clone()]);
const restInfluences = new Map(primitives.map(({ mesh }) => [mesh, [...(mesh.morphTargetInfluences ?? [])]]));
const morphed = primitives.some(({ mesh }) => mesh.morphTargetInfluences?.length);
const isMorphTrack = (track) => THREE.PropertyBinding.parseTrackName(track.name).propertyName === 'morphTargetInfluences';

function pose(clip, time) {
  for (const [i, [p, q, s]] of rest) {
    const o = nodeObject.get(i);
    o.position.copy(p);
    o.quaternion.copy(q);
    o.scale.copy(s);
  }
  for (const [mesh, influences] of restInfluences) mesh.morphTargetInfluences?.splice(0, influences.length, ...influences);
  if (clip) {
    for (const track of clip.tracks) {
      const { nodeName, propertyName } = THREE.PropertyBinding.parseTrackName(track.name);
      const target = THREE.PropertyBinding.findNode(scene, nodeName);
      const value = track.createInterpolant().evaluate(time);
      if (propertyName === 'morphTargetInfluences') {
        target.morphTargetInfluences.splice(0, value.length, ...value);
      } else {
        target[propertyName].fromArray(value);
      }
    }
  }
  scene.updateMatrixWorld(true);
}

function positions(entry) {
  const { mesh } = entry;
  const position = mesh.geometry.attributes.position;
  const count = position.count;
  const stride = Math.max(1, Math.ceil(count / maxVertices));
  const out = [];
  const v = new THREE.Vector3();
  const m = new THREE.Matrix4();
  const joint = new THREE.Matrix4();
  for (let i = 0; i < count; i += stride) {
    THREE.Mesh.prototype.getVertexPosition.call(mesh, i, v);
    if (mesh.isSkinnedMesh) {
      const bones = mesh.skeleton.bones;
      const inverses = mesh.skeleton.boneInverses;
      const ji = mesh.geometry.attributes.skinIndex;
      const wi = mesh.geometry.attributes.skinWeight;
      const w = [wi.getX(i), wi.getY(i), wi.getZ(i), wi.getW(i)];
      const j = [ji.getX(i), ji.getY(i), ji.getZ(i), ji.getW(i)];
      const sum = w.reduce((a, b) => a + b, 0);
      const e = new Array(16).fill(0);
      for (let k = 0; k < 4; k++) {
        if (w[k] === 0) continue;
        joint.multiplyMatrices(bones[j[k]].matrixWorld, inverses[j[k]]);
        for (let c = 0; c < 16; c++) e[c] += (w[k] / sum) * joint.elements[c];
      }
      m.fromArray(e);
      v.applyMatrix4(m);
    } else {
      v.applyMatrix4(mesh.matrixWorld);
    }
    out.push({ vertex: i, position: [v.x, v.y, v.z] });
  }
  return out;
}

// A clip with `weights` tracks is also sampled, on every timeline, at its first four keys and
// a half and a quarter of the way between them.
function sampleTimes(clip) {
  const keys = clip.tracks[0].times;
  const d = clip.duration;
  const times = [-0.25, 0, keys[Math.min(1, keys.length - 1)], d * 0.37, d * 0.81, d, d + 0.5];
  if (keys.length > 2) times.push((keys[1] + keys[2]) / 2);
  if (clip.tracks.some(isMorphTrack)) {
    for (const track of clip.tracks) {
      const first = Array.from(track.times.slice(0, 4));
      times.push(...first);
      for (let k = 0; k + 1 < first.length; k++) {
        times.push((first[k] + first[k + 1]) / 2, first[k] + (first[k + 1] - first[k]) / 4);
      }
    }
  }
  if (keys.length <= 16) times.push(...keys);
  return [...new Set(times.map((t) => Math.fround(t)))].sort((a, b) => a - b);
}

const clips = gltf.animations.length ? gltf.animations.map((c, i) => [i, c]) : [[null, null]];
const samples = [];
for (const [index, clip] of clips) {
  for (const time of clip ? sampleTimes(clip) : [0]) {
    pose(clip, time);
    const nodes = [...nodeObject.keys()].sort((a, b) => a - b)
      .map((i) => ({ index: i, world: Array.from(nodeObject.get(i).matrixWorld.elements) }));
    const meshes = primitives.map((p) => ({
      node: p.node,
      primitive: p.primitive,
      skinned: !!p.mesh.isSkinnedMesh,
      ...(morphed ? { weights: [...(p.mesh.morphTargetInfluences ?? [])] } : {}),
      vertices: positions(p),
    }));
    samples.push({ clip: index, time, nodes, meshes });
  }
}
writeFileSync(outPath, JSON.stringify({
  model: basename(model),
  generator: `three.js ${THREE.REVISION} GLTFLoader via tools/reference/three_pose.mjs`,
  samples,
}, (key, value) => (typeof value === 'number' && !Number.isInteger(value) ? Number(value.toPrecision(9)) : value)) + '\n');
console.log(`${outPath}: ${samples.length} samples`);
