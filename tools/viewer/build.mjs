// Bundles the replay page and the pendant, each into one self-contained HTML file: three.js and
// our code are inlined, so a page loads nothing from the network. kr210ctl view fills in the
// replay's data marker; kr210ctl serve serves OUT_DIR/pendant/ (the pendant asks the API itself).
// Usage: node build.mjs [OUT_DIR]   (default: <repo>/build/viewer)
//   writes OUT_DIR/viewer.html and OUT_DIR/pendant/index.html
import { build } from 'esbuild';
import { mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const outDir = resolve(process.argv[2] ?? join(here, '..', '..', 'build', 'viewer'));

/** Bundles `entry` and inlines it into `template` at `jsMarker`; returns the HTML text. */
async function bundle(entry, templatePath, jsMarker, otherMarkers) {
  const result = await build({
    entryPoints: [entry],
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
  const template = readFileSync(templatePath, 'utf8');
  for (const marker of [jsMarker, ...otherMarkers]) {
    if (template.split(marker).length !== 2) {
      throw new Error(`${templatePath} must hold the marker ${marker} exactly once`);
    }
  }
  return template.replace(jsMarker, () => js);
}

function write(path, html) {
  mkdirSync(dirname(path), { recursive: true });
  writeFileSync(path, html);
  console.log(`viewer: wrote ${path} (${(html.length / 1024).toFixed(0)} KiB)`);
}

// The replay page, filled with a run by `kr210ctl view`.
write(join(outDir, 'viewer.html'),
  await bundle(join(here, 'src', 'main.js'), join(here, 'src', 'index.html'), '/*KR210_VIEWER_JS*/',
    ['<!--KR210_DATA-->']));
// The pendant, served as static files by `kr210ctl serve` (installed to share/kr210/pendant).
write(join(outDir, 'pendant', 'index.html'),
  await bundle(join(here, 'src', 'pendant', 'pendant.js'), join(here, 'src', 'pendant', 'index.html'),
    '/*KR210_PENDANT_JS*/', []));
