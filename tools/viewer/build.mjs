// Bundles the replay page into one self-contained HTML file: three.js and our code are inlined,
// so the page loads nothing from the network. kr210ctl view fills in the data marker.
// Usage: node build.mjs [OUT_DIR]   (default: <repo>/build/viewer)
import { build } from 'esbuild';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const outDir = resolve(process.argv[2] ?? join(here, '..', '..', 'build', 'viewer'));

const result = await build({
  entryPoints: [join(here, 'src', 'main.js')],
  bundle: true,
  format: 'iife',
  minify: true,
  target: 'es2020',
  legalComments: 'none',
  write: false,
  logLevel: 'warning',
});
let js = result.outputFiles[0].text;
// Inside an inline <script>, "</script" ends the element and "<!--" changes how it is parsed;
// "<\/" and "<\!" mean the same inside JS strings and regular expressions.
js = js.replaceAll('</script', '<\\/script').replaceAll('<!--', '<\\!--');

const template = readFileSync(join(here, 'src', 'index.html'), 'utf8');
const jsMarker = '/*KR210_VIEWER_JS*/';
if (template.split(jsMarker).length !== 2 || template.split('<!--KR210_DATA-->').length !== 2) {
  throw new Error('src/index.html must hold each marker exactly once');
}
const html = template.replace(jsMarker, () => js);
mkdirSync(outDir, { recursive: true });
writeFileSync(join(outDir, 'viewer.html'), html);
console.log(`viewer: wrote ${join(outDir, 'viewer.html')} (${(html.length / 1024).toFixed(0)} KiB)`);
