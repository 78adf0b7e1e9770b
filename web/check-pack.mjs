// check-pack.mjs — run by `npm pack` / `npm publish` (the `prepack` script): refuses to package a
// demo pack that must not be redistributed (`lbssd export-web --data`: SCAPE's licence forbids
// it; its META says "redistributable": false) and a package without its built files.
//   node check-pack.mjs [PACK]     (default demo/demo.lbssdweb; exit status 1 when refused)
import { readFileSync, existsSync } from 'node:fs';
import { readPack } from './pack.mjs';

const here = new URL('./', import.meta.url);
const packPath = process.argv[2] ?? new URL('demo/demo.lbssdweb', here);
if (process.argv[2] === undefined) {
  const missing = ['lbssd.wasm', 'geometry.wasm', 'demo/demo.lbssdweb', 'vendor/three.module.js'].filter((f) => !existsSync(new URL(f, here)));
  if (missing.length) {
    console.error(`check-pack: missing ${missing.join(', ')}: run web/build.sh first`);
    process.exit(1);
  }
}
const raw = readFileSync(packPath);
const meta = readPack(raw.buffer.slice(raw.byteOffset, raw.byteOffset + raw.byteLength)).meta;
if (meta.redistributable !== true) {
  console.error(`check-pack: ${packPath} is "${meta.title}", which must not be redistributed; rebuild the procedural pack with \`lbssd export-web -o web/demo\` before packing`);
  process.exit(1);
}
console.log(`check-pack: ok (${meta.title})`);
