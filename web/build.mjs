// Bundles the viewer for atlasd to serve: index.html at the top of the
// output folder, everything else flat in assets/ (atlasd serves /assets/{file}
// only, one path segment): the script and style bundles and three.js's
// Draco decoder (wasm, its JS wrapper, and the asm.js fallback), which
// DRACOLoader fetches from /assets/ at run time. No network at build or run
// time: everything comes from node_modules.
//   node build.mjs --outdir DIR
import { build } from 'esbuild';
import { copyFileSync, existsSync, mkdirSync, readdirSync, rmSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const at = args.indexOf('--outdir');
const outdir = resolve(at >= 0 && args[at + 1] ? args[at + 1] : join(here, '..', 'build', 'web'));

if (!existsSync(join(here, 'node_modules', 'three'))) {
  console.error(`web/build.mjs: ${join(here, 'node_modules')} is missing: run \`make deps\` (npm ci in web/)`);
  process.exit(1);
}

const assets = join(outdir, 'assets');
rmSync(assets, { recursive: true, force: true });
mkdirSync(assets, { recursive: true });

await build({
  entryPoints: { viewer: join(here, 'src', 'main.js') },
  bundle: true,
  format: 'esm',
  target: ['es2022'],
  minify: true,
  sourcemap: true,
  outdir: assets,
  logLevel: 'warning',
  legalComments: 'linked',
});

const draco = join(here, 'node_modules', 'three', 'examples', 'jsm', 'libs', 'draco', 'gltf');
for (const name of ['draco_decoder.wasm', 'draco_wasm_wrapper.js', 'draco_decoder.js']) {
  copyFileSync(join(draco, name), join(assets, name));
}
copyFileSync(join(here, 'index.html'), join(outdir, 'index.html'));
console.log(`web viewer: ${outdir} (${readdirSync(assets).join(', ')})`);
