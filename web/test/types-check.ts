// A consumer of the package, type-checked by test/package.test.mjs (`tsc -p test/tsconfig.json`):
// it imports through the package's own name and `exports` map, as a bundler user would.
import { load, Descriptors, LbssdError, ErrorCode, type Matches } from 'lbssd';
import { loadGeometry, GeometryError, type Progress, type MapResult } from 'lbssd/geometry';
import { readPack } from 'lbssd/pack';
import { correspondenceText, hitRate, mapText } from 'lbssd/correspondence';

export async function correspond(a: Uint8Array, b: Uint8Array, pack: ArrayBuffer): Promise<string> {
  const lb = await load();
  const geo = await loadGeometry();
  const p = readPack(pack);
  const model = lb.loadModel(p.model);
  const onProgress = (x: Progress): void => {
    if (x.stage === 'lanczos') console.log(`${x.done}/${x.total}, ${x.converged} of ${x.wanted}`);
  };
  const codes: Descriptors[] = [];
  for (const [bytes, name] of [[a, 'a.obj'], [b, 'b.ply']] as const) {
    try {
      const mesh = geo.parseMesh(bytes, name);
      const s = geo.spectrum(mesh, model.eigenpairs, onProgress);
      const sp = lb.loadSpectrum(Float32Array.from(s.eigenvalues), s.rows);
      codes.push(model.encode(sp));
      sp.release();
      mesh.release();
    } catch (e) {
      if (e instanceof GeometryError || (e instanceof LbssdError && e.code === ErrorCode.NON_FINITE)) throw e;
      throw e;
    }
  }
  const m: Matches = lb.match(codes[0], codes[1]);
  const meshes = [geo.parseMesh(a, 'a.obj'), geo.parseMesh(b, 'b.ply')];
  for (const mesh of meshes) geo.spectrum(mesh, geo.refineEigenpairs(model.eigenpairs));
  const refined: MapResult = geo.correspond(meshes[0], meshes[1], codes[0], codes[1], { onProgress });
  if (refined.mirrored) console.log(mapText(refined.map));
  if (p.groundTruth) console.log(hitRate(codes[0], codes[1], p.groundTruth, 1));
  return correspondenceText(m);
}
