// The demo page. On load: the pack (a trained model and two test shapes of its protocol) is
// encoded and matched in the core module and measured against its ground truth, and the Web
// Worker (web/worker.mjs: both modules) is started, so that nothing is fetched after the page
// has loaded. Then a person may drop or pick two meshes of their own: the worker parses them,
// computes their eigenpairs, encodes, matches and refines the map as `lbssd correspond` does;
// the page colours both shapes and offers the refined map and the raw matches as text files. State for tests and the curious: `window.lbssdDemo`.
import { load } from './lbssd.mjs';
import { readPack } from './pack.mjs';
import { hitRate, top1Rate, mutualCount, positionColours, matchedColours, correspondenceText, mapText } from './correspondence.mjs';

const $ = (id) => document.getElementById(id);
const state = (window.lbssdDemo = { pack: null, own: null, progress: [] });

function setStatus(s, text) {
  $('status').dataset.state = s;
  $('status').textContent = text;
}

const pct = (x) => `${(100 * x).toFixed(1)}%`;

// ── 3D view ───────────────────────────────────────────────────────────────────────────────
let viewer = null;

async function makeViewer() {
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
  // Far enough that both shapes (x in ±3.1, y in ±1.4, see show()) fit the view whatever its
  // aspect; the direction the user rotated to is kept.
  const fit = () => {
    const t = Math.tan(THREE.MathUtils.degToRad(camera.fov / 2));
    camera.position.setLength(Math.max(1.7 / t, 3.3 / (t * camera.aspect)));
  };
  fit();
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(2, 3, 4);
  scene.add(sun);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = true;
  renderer.setAnimationLoop(() => {
    controls.update();
    renderer.render(scene, camera);
  });
  window.addEventListener('resize', () => {
    camera.aspect = host.clientWidth / host.clientHeight;
    camera.updateProjectionMatrix();
    fit();
    renderer.setSize(host.clientWidth, host.clientHeight);
  });
  let meshes = [];
  return {
    /** Replaces the shown pair: shapes [{positions, faces}], colours [Float32Array 3n]. */
    show(shapes, colours) {
      for (const m of meshes) {
        scene.remove(m);
        m.geometry.dispose();
        m.material.dispose();
      }
      meshes = shapes.map((shape, i) => {
        const g = new THREE.BufferGeometry();
        g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(shape.positions), 3));
        g.setAttribute('color', new THREE.BufferAttribute(colours[i], 3));
        g.setIndex(new THREE.BufferAttribute(new Uint32Array(shape.faces), 1));
        g.computeVertexNormals();
        g.center();
        g.computeBoundingSphere();
        const mesh = new THREE.Mesh(g, new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.8, side: THREE.DoubleSide }));
        // Each shape scaled to the same size, whatever its units.
        mesh.scale.setScalar(1.4 / (g.boundingSphere.radius || 1));
        mesh.position.x = i === 0 ? -1.7 : 1.7;
        mesh.rotation.x = -0.5;
        scene.add(mesh);
        return mesh;
      });
    },
  };
}

async function show(shapes, colours, label) {
  $('view-label').textContent = label;
  try {
    viewer ??= await makeViewer();
    viewer.show(shapes, colours);
    document.body.dataset.webgl = 'ok';
  } catch (e) {
    document.body.dataset.webgl = 'failed';
    $('view-label').textContent = `3D view unavailable: ${e.message}`;
  }
}

// ── the packed pair ───────────────────────────────────────────────────────────────────────
function describePack(pack, modelSummary) {
  const m = pack.meta;
  $('note').textContent = `${m.title}. Model: ${m.model}. Shapes: ${m.shapes}.`;
  $('model').textContent = `${modelSummary} — ${m.model}`;
  const e = m.expected;
  $('expected').textContent = e
    ? `hit@1% ${pct(e.hit1)}, Fig5 ${e.fig5.toFixed(1)} of 100 (mean over ${e.pairs} test pairs; ${m.protocol})`
    : 'not stated by this pack';
}

function showPackPair(lb, pack) {
  const [a, b] = pack.shapes;
  const model = lb.loadModel(pack.model);
  const t0 = performance.now();
  const sa = lb.loadSpectrum(a.eigenvalues, a.rows);
  const sb = lb.loadSpectrum(b.eigenvalues, b.rows);
  const codesA = model.encode(sa);
  const codesB = model.encode(sb);
  const t1 = performance.now();
  const ab = lb.match(codesA, codesB);
  const ba = lb.match(codesB, codesA);
  const t2 = performance.now();
  const summary = model.summary;
  for (const x of [sa, sb, model]) x.release();
  const gt = pack.groundTruth;
  const hit1 = gt ? hitRate(codesA, codesB, gt, 1) : null;
  const top1 = gt ? top1Rate(ab, gt) : null;
  const result = { names: [a.name, b.name], vertices: [a.vertices, b.vertices], codes: [codesA, codesB], ab, ba, hit1, top1 };
  result.mutual = mutualCount(ab, ba);
  result.timings = { encode: t1 - t0, match: t2 - t1 };
  state.pack = result;
  describePack(pack, summary);
  showNumbers(result, gt ? pack.meta.groundTruth : null);
  $('refinement').textContent = 'none (raw Hamming top-1 matches, as lbssd match)';
  $('legend').textContent = 'Left: the query shape A, coloured by position. Right: the target B; each vertex takes the colour of its matched vertex of A, so matched vertices share a colour. Drag to rotate.';
  const colA = positionColours(a.positions);
  return show([a, b], [colA, matchedColours(colA, ba)], `${a.name} → ${b.name} (the pack's test pair)`);
}

function showNumbers(r, truthNote) {
  $('shapes').textContent = `${r.names[0]} / ${r.names[1]}`;
  $('vertices').textContent = `${r.vertices[0]} / ${r.vertices[1]}`;
  $('hit1').textContent = r.hit1 === null ? 'no ground truth for these meshes' : `${pct(r.hit1)} (ground truth: ${truthNote})`;
  $('top1').textContent = r.top1 === null ? '–' : pct(r.top1);
  $('mutual').textContent = `${r.mutual} of ${r.vertices[0]}`;
  $('times').textContent = Object.entries(r.timings)
    .map(([k, v]) => `${k} ${v < 1000 ? `${v.toFixed(0)} ms` : `${(v / 1000).toFixed(1)} s`}`)
    .join(', ');
}

// ── a person's own meshes, in the worker ─────────────────────────────────────────────────
let worker = null;
let workerReady = null;
let modelBytes = null;
const chosen = [null, null];
let saved = { map: null, raw: null };
/** What the own-mesh view shows: the refined map, or the raw matches (the toggle). */
let ownView = null;

function startWorker() {
  worker?.terminate();
  worker = new Worker(new URL('./worker.mjs', import.meta.url), { type: 'module' });
  workerReady = new Promise((resolve, reject) => {
    worker.onmessage = (ev) => {
      const m = ev.data;
      if (m.type === 'ready') {
        $('max-vertices').textContent = String(m.maxVertices);
        worker.onmessage = onWorkerMessage;
        resolve(m);
      } else if (m.type === 'error') reject(new Error(m.message));
    };
    worker.onerror = (e) => reject(new Error(e.message || 'the worker failed to start'));
  });
  return workerReady;
}

function fileLabel(i) {
  return i === 0 ? 'A' : i === 1 ? 'B' : 'both';
}

function onWorkerMessage(ev) {
  const m = ev.data;
  if (m.type === 'progress') {
    state.progress.push(m);
    const who = m.file === null ? '' : `${fileLabel(m.file)} (${chosen[m.file]?.name}): `;
    const bar = $('progress');
    if (m.stage === 'lanczos') {
      bar.max = m.total;
      bar.value = m.done;
      $('progress-text').textContent = `${who}eigensolver: ${m.done} of at most ${m.total} Krylov vectors, ${m.converged} of ${m.wanted} eigenpairs converged${m.restarts ? `, ${m.restarts} restarts` : ''}`;
    } else {
      bar.removeAttribute('value');
      const words = { parse: 'reading the file', operators: 'building the cotangent Laplacian', factor: 'factoring L − σM', refine: 'eigensolver: final refinement and checks', encode: 'encoding both shapes', match: 'matching', 'correspondence-refinement': 'refining the correspondence (ZoomOut + orientation cue)' };
      const steps = m.stage === 'correspondence-refinement' && m.total > 1 ? `: step ${m.done} of ${m.total}${m.converged ? `, ${m.converged} eigenfunctions` : ''}` : '';
      if (steps) {
        bar.max = m.total;
        bar.value = m.done;
      }
      $('progress-text').textContent = `${who}${words[m.stage] ?? m.stage}${steps}…`;
    }
  } else if (m.type === 'error') {
    finishRun();
    showError(m.message);
    if (m.fatal) startWorker().catch(() => {});
  } else if (m.type === 'result') {
    finishRun();
    showOwnResult(m);
  }
}

function showError(message) {
  $('error').hidden = false;
  $('error').textContent = message;
  setStatus('failed', 'your meshes could not be matched (see the message above the table); the shapes on screen are unchanged');
}

function finishRun() {
  $('run').disabled = !(chosen[0] && chosen[1]);
  $('cancel').hidden = true;
  $('progress').hidden = true;
  $('progress-text').textContent = '';
}

function showOwnResult(m) {
  const [a, b] = m.shapes;
  const codes = m.shapes.map((s) => ({ bits: s.bits, bytes: new Uint8Array(s.codes), count: s.vertices }));
  const r = { names: [a.name, b.name], vertices: [a.vertices, b.vertices], codes, ab: m.ab, ba: m.ba, hit1: null, top1: null };
  r.mutual = mutualCount(m.ab, m.ba);
  r.timings = Object.fromEntries(
    Object.entries({ parse: m.timings.parse, 'eigenpairs A': m.timings.eigen0, 'eigenpairs B': m.timings.eigen1, encode: m.timings.encode, match: m.timings.match, refinement: m.timings.refinement }),
  );
  r.eigenvalues = [a.eigenvalues, b.eigenvalues];
  r.maxResidual = [a.maxResidual, b.maxResidual];
  r.warnings = [a.warnings, b.warnings];
  r.checksums = [a.checksum, b.checksum];
  r.refined = m.refined;
  state.own = r;
  showNumbers(r, null);
  const f = m.refined;
  const refinedOk = Boolean(f.map);
  $('refinement').dataset.state = refinedOk ? (f.mirrored ? 'mirrored' : 'refined') : 'refused';
  $('refinement').textContent = refinedOk
    ? `${f.method} (lbssd correspond's defaults): mapped triangles: ${(100 * f.preserved).toFixed(1)}% of A's area keeps its orientation, ${(100 * f.reversed).toFixed(1)}% is turned over${f.mirrored ? ' — warning: the map turns most of A\'s triangles over: it is a mirror (left/right) map; check that both meshes\' faces point outward' : ''}`
    : `not refined: ${f.error} — the raw Hamming matches are shown and saved`;
  const warn = [a, b].flatMap((sh) => sh.warnings.map((w) => `${sh.name}: warning: ${w}`));
  $('progress-text').textContent = warn.join('\n');
  const stem = (n) => n.replace(/\.[^.]*$/, '');
  const base = `${stem(a.name)}_to_${stem(b.name)}`;
  saved = {
    map: refinedOk ? { name: `${base}.map.txt`, text: mapText(f.map) } : null,
    raw: { name: `${base}.corr.txt`, text: correspondenceText(m.ab) },
  };
  $('save').disabled = !refinedOk;
  $('save-raw').disabled = false;
  $('show-raw').disabled = !refinedOk;
  $('show-raw').checked = !refinedOk;
  ownView = { a, b, map: refinedOk ? f.map : null, raw: m.ab.index };
  showOwnView().then(() =>
    setStatus('result', `done: your ${a.vertices} + ${b.vertices} vertices matched${refinedOk ? ' and refined' : ''} in this page (eigenpairs in ${((m.timings.eigen0 + m.timings.eigen1) / 1000).toFixed(1)} s)`),
  );
}

/**
 * Draws the own meshes as `lbssd correspond --ply` colours them: B by position, each vertex of A
 * with the colour of its image on B — through the refined map, or the raw matches (toggle).
 */
function showOwnView() {
  const { a, b, map, raw } = ownView;
  const useRaw = $('show-raw').checked || !map;
  const colB = positionColours(b.positions);
  $('legend').textContent = `Right: the target B, coloured by position. Left: the query A; each vertex takes the colour of its image on B under the ${useRaw ? 'raw Hamming matches (lbssd match)' : 'refined map (lbssd correspond)'}, so matched vertices share a colour. Drag to rotate.`;
  document.body.dataset.view = useRaw ? 'raw' : 'refined';
  return show([a, b], [matchedColours(colB, useRaw ? raw : map), colB], `${a.name} → ${b.name} (your meshes, ${useRaw ? 'raw matches' : 'refined map'})`);
}

async function runOwn() {
  $('error').hidden = true;
  $('save').disabled = true;
  $('save-raw').disabled = true;
  $('run').disabled = true;
  $('cancel').hidden = false;
  $('progress').hidden = false;
  state.progress = [];
  setStatus('computing', `computing: ${chosen[0].name} → ${chosen[1].name}`);
  try {
    await workerReady;
  } catch (e) {
    finishRun();
    showError(`the geometry worker is unavailable: ${e.message}`);
    return;
  }
  const files = await Promise.all(chosen.map(async (f) => ({ name: f.name, bytes: await f.arrayBuffer() })));
  worker.postMessage({ type: 'run', files, model: modelBytes.slice().buffer }, files.map((f) => f.bytes));
}

function choose(i, file) {
  chosen[i] = file ?? null;
  $('run').disabled = !(chosen[0] && chosen[1]);
}

function wireUploads() {
  $('file-a').addEventListener('change', (e) => choose(0, e.target.files[0]));
  $('file-b').addEventListener('change', (e) => choose(1, e.target.files[0]));
  const drop = $('drop');
  drop.addEventListener('dragover', (e) => {
    e.preventDefault();
    drop.classList.add('over');
  });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    const files = [...e.dataTransfer.files];
    // The file inputs show the dropped files too (assigning `files` fires no change event).
    const pick = (i, f) => {
      choose(i, f);
      const t = new DataTransfer();
      t.items.add(f);
      $(i === 0 ? 'file-a' : 'file-b').files = t.files;
    };
    if (files.length >= 2) {
      pick(0, files[0]);
      pick(1, files[1]);
    } else if (files.length === 1) {
      pick(chosen[0] ? 1 : 0, files[0]);
    }
    $('progress-text').textContent = `A: ${chosen[0]?.name ?? '–'}, B: ${chosen[1]?.name ?? '–'}`;
  });
  $('run').addEventListener('click', runOwn);
  $('cancel').addEventListener('click', () => {
    finishRun();
    startWorker().catch(() => {});
    setStatus('done', 'cancelled; the shapes on screen are unchanged');
  });
  const download = (file) => {
    if (!file) return;
    const url = URL.createObjectURL(new Blob([file.text], { type: 'text/plain' }));
    const a = document.createElement('a');
    a.href = url;
    a.download = file.name;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10_000);
  };
  $('save').addEventListener('click', () => download(saved.map));
  $('save-raw').addEventListener('click', () => download(saved.raw));
  $('show-raw').addEventListener('change', () => {
    if (ownView) showOwnView();
  });
}

async function main() {
  wireUploads();
  const ready = startWorker();
  const [packBuffer, lb] = await Promise.all([
    fetch('demo/demo.lbssdweb').then((r) => {
      if (!r.ok) throw new Error(`cannot fetch demo/demo.lbssdweb: HTTP ${r.status} (run web/build.sh)`);
      return r.arrayBuffer();
    }),
    load(),
  ]);
  const pack = readPack(packBuffer);
  modelBytes = pack.model;
  await showPackPair(lb, pack);
  try {
    await ready;
  } catch (e) {
    showError(`the geometry worker is unavailable: ${e.message}`);
  }
  const r = state.pack;
  setStatus('done', `done: ${r.vertices[0]} + ${r.vertices[1]} vertices encoded and matched in this page; hit@1% ${r.hit1 === null ? '–' : pct(r.hit1)}`);
}

main().catch((e) => {
  console.error(e);
  setStatus('error', `error: ${e.message}`);
});
