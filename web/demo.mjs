// The demo page: load the pack and the module, encode both shapes, match them, show the result.
import { load } from './lbssd.mjs';
import { readPack } from './pack.mjs';

const $ = (id) => document.getElementById(id);

function setStatus(state, text) {
  const s = $('status');
  s.dataset.state = state;
  s.textContent = text;
}

/** A colour per vertex from its position in the bounding box (hue around z, lightness by y). */
function positionColours(positions) {
  const n = positions.length / 3;
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let v = 0; v < n; v++) {
    for (let k = 0; k < 3; k++) {
      lo[k] = Math.min(lo[k], positions[3 * v + k]);
      hi[k] = Math.max(hi[k], positions[3 * v + k]);
    }
  }
  const c = new Float32Array(3 * n);
  for (let v = 0; v < n; v++) {
    for (let k = 0; k < 3; k++) {
      c[3 * v + k] = 0.15 + 0.85 * (positions[3 * v + k] - lo[k]) / (hi[k] - lo[k] || 1);
    }
  }
  return c;
}

function diagonal(positions) {
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < positions.length; i++) {
    lo[i % 3] = Math.min(lo[i % 3], positions[i]);
    hi[i % 3] = Math.max(hi[i % 3], positions[i]);
  }
  return Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
}

async function render(shapes, colours) {
  const THREE = await import('three');
  const { OrbitControls } = await import('three/addons/controls/OrbitControls.js');
  const host = $('view');
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.setSize(host.clientWidth, host.clientHeight);
  host.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1a1a1a);
  const camera = new THREE.PerspectiveCamera(35, host.clientWidth / host.clientHeight, 0.1, 100);
  camera.position.set(0, 0.6, 7.5);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(2, 3, 4);
  scene.add(sun);
  shapes.forEach((shape, i) => {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(shape.positions, 3));
    g.setAttribute('color', new THREE.BufferAttribute(colours[i], 3));
    g.setIndex(new THREE.BufferAttribute(shape.faces, 1));
    g.computeVertexNormals();
    g.center();
    const mesh = new THREE.Mesh(g, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.8 }));
    mesh.position.x = i === 0 ? -1.7 : 1.7;
    mesh.rotation.x = -0.5;
    scene.add(mesh);
  });
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = true;
  renderer.setAnimationLoop(() => {
    controls.update();
    renderer.render(scene, camera);
  });
  window.addEventListener('resize', () => {
    camera.aspect = host.clientWidth / host.clientHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(host.clientWidth, host.clientHeight);
  });
}

async function main() {
  const [packBuffer, lb] = await Promise.all([
    fetch('demo/demo.lbssdweb').then((r) => {
      if (!r.ok) throw new Error(`cannot fetch demo/demo.lbssdweb: HTTP ${r.status} (run web/build.sh)`);
      return r.arrayBuffer();
    }),
    load(),
  ]);
  const pack = readPack(packBuffer);
  $('note').textContent = `${pack.meta.title} — ${pack.meta.model}. Shapes: ${pack.meta.shapes}.`;
  const [a, b] = pack.shapes;
  const model = lb.loadModel(pack.model);
  $('model').textContent = model.summary;
  $('vertices').textContent = `${a.vertices} / ${b.vertices}`;

  const t0 = performance.now();
  const sa = lb.loadSpectrum(a.eigenvalues, a.rows);
  const sb = lb.loadSpectrum(b.eigenvalues, b.rows);
  const codesA = model.encode(sa);
  const codesB = model.encode(sb);
  const t1 = performance.now();
  const ab = lb.match(codesA, codesB);
  const ba = lb.match(codesB, codesA);
  const t2 = performance.now();

  const gt = pack.groundTruth;
  let correct = 0;
  let mutual = 0;
  let near = 0;
  const tol = 0.05 * diagonal(b.positions);
  for (let i = 0; i < a.vertices; i++) {
    const j = ab.index[i];
    if (ba.index[j] === i) mutual++;
    if (gt) {
      if (j === gt[i]) correct++;
      const t = gt[i];
      const d = Math.hypot(
        b.positions[3 * j] - b.positions[3 * t],
        b.positions[3 * j + 1] - b.positions[3 * t + 1],
        b.positions[3 * j + 2] - b.positions[3 * t + 2],
      );
      if (d <= tol) near++;
    }
  }
  $('encode-ms').textContent = (t1 - t0).toFixed(1);
  $('match-ms').textContent = (t2 - t1).toFixed(1);
  $('correct').textContent = gt ? String(correct) : 'no ground truth';
  $('mutual').textContent = String(mutual);
  $('near').textContent = gt ? `${near} (${((100 * near) / a.vertices).toFixed(1)}%)` : '–';
  sa.release();
  sb.release();
  model.release();

  const colA = positionColours(a.positions);
  const colB = new Float32Array(3 * b.vertices);
  for (let j = 0; j < b.vertices; j++) colB.set(colA.subarray(3 * ba.index[j], 3 * ba.index[j] + 3), 3 * j);
  try {
    await render([a, b], [colA, colB]);
    document.body.dataset.webgl = 'ok';
  } catch (e) {
    document.body.dataset.webgl = 'failed';
    $('view').textContent = `3D view unavailable: ${e.message}`;
  }
  setStatus('done', `done: ${a.vertices} + ${b.vertices} vertices encoded and matched in this page`);
}

main().catch((e) => {
  console.error(e);
  setStatus('error', `error: ${e.message}`);
});
