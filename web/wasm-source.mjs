// wasm-source.mjs — how lbssd.mjs and geometry.mjs find their module's bytes: a URL or path
// (relative to this folder), a URL object, the bytes, or a compiled WebAssembly.Module; `file:`
// URLs are read from disk in Node, everything else is fetched.

const isNode = typeof process !== 'undefined' && !!process.versions?.node;

/**
 * The module's bytes (or the module itself) for `source`, or for `fallback` (a file name in this
 * folder) when `source` is undefined.
 * @param {string|URL|ArrayBuffer|ArrayBufferView|WebAssembly.Module|undefined} source
 * @param {string} fallback
 */
export async function readWasmSource(source, fallback) {
  if (source instanceof WebAssembly.Module) return source;
  if (source instanceof ArrayBuffer || ArrayBuffer.isView(source)) return source;
  const url = new URL(source ?? `./${fallback}`, import.meta.url);
  if (url.protocol === 'file:' && isNode) {
    const { readFile } = await import('node:fs/promises');
    return readFile(url);
  }
  const response = await fetch(url);
  if (!response.ok) throw new Error(`lbssd: cannot fetch ${url}: HTTP ${response.status}`);
  return response.arrayBuffer();
}

/** Instantiates `bytes` (or a compiled module) with `imports`; returns the instance. */
export async function instantiate(bytes, imports) {
  return bytes instanceof WebAssembly.Module ? WebAssembly.instantiate(bytes, imports) : (await WebAssembly.instantiate(bytes, imports)).instance;
}
