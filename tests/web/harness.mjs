// What the browser tests share: their command line, the checks they count,
// child processes, a live atlasd on a loopback port the kernel picks, and
// Debian's headless Chromium (through playwright-core) with the page's
// problems collected. Each test calls finish() last: it prints
// "N passed, N failed" and exits 1 on any failure.
import { spawn, spawnSync } from 'node:child_process';
import { existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import { join, resolve } from 'node:path';

export const CHROMIUM = '/usr/bin/chromium';

// --key value pairs, each value a path; exits 2 naming a missing key.
export function parseArgs(script, required) {
  const args = {};
  for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = resolve(process.argv[i + 1]);
  for (const k of required) {
    if (!args[k]) {
      console.error(`${script}: --${k} is required`);
      process.exit(2);
    }
  }
  return args;
}

// playwright-core's chromium from the test's node_modules, or exit 1 when
// Debian's chromium is missing.
export function loadChromium(script, nodeModules) {
  if (!existsSync(CHROMIUM)) {
    console.error(`${script}: ${CHROMIUM} not found: make deps installs Debian's chromium`);
    process.exit(1);
  }
  const require = createRequire(join(nodeModules, 'noop.js'));
  return require('playwright-core').chromium;
}

// The closed network: no background connections, no component updates;
// WebGL through SwiftShader, since there is no GPU.
export function launchBrowser(chromium) {
  return chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
}

// Console errors, page errors, HTTP errors and failed requests of `page`,
// pushed to `problems`.
export function collectProblems(page, problems) {
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('response', (r) => {
    if (r.status() >= 400) problems.push(`HTTP ${r.status()} ${r.url()}`);
  });
  page.on('requestfailed', (r) => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  return problems;
}

let passed = 0;
let failed = 0;
export function check(name, ok, detail = '') {
  if (ok) {
    ++passed;
    console.log(`ok: ${name}`);
  } else {
    ++failed;
    console.log(`FAILED: ${name}${detail ? ` (${detail})` : ''}`);
  }
  return ok;
}

// Runs `main`, counting a throw as a failure, then `cleanup`; prints the
// counts and exits.
export async function finish(main, cleanup) {
  try {
    await main();
  } catch (err) {
    ++failed;
    console.log(`FAILED: ${err.stack || err}`);
  } finally {
    await cleanup();
  }
  console.log(`${passed} passed, ${failed} failed`);
  process.exit(failed === 0 ? 0 : 1);
}

export function run(cmd, argv, options = {}) {
  const r = spawnSync(cmd, argv, { encoding: 'utf8', ...options });
  if (r.status !== 0) throw new Error(`${cmd} ${argv.join(' ')} exited ${r.status}: ${r.stderr}`);
  return r.stdout;
}

// One atlasd at a time: start() resolves to its port (from its "listening
// on" line), its log going to `onLog`; stop() sends SIGTERM and waits.
export class Atlasd {
  constructor(binary, webRoot) {
    this.binary = binary;
    this.webRoot = webRoot;
    this.child = null;
  }

  start(db, extra, onLog) {
    this.child = spawn(this.binary, ['--db', db, '--listen', '127.0.0.1:0', '--web-root', this.webRoot,
      '--mesh-workers', '1', '--log-level', 'warn', ...extra], { stdio: ['ignore', 'pipe', 'pipe'] });
    const child = this.child;
    child.stderr.on('data', onLog);
    return new Promise((resolvePort, reject) => {
      let out = '';
      child.stdout.on('data', (d) => {
        out += d;
        const m = /listening on http:\/\/[0-9.]+:(\d+)/.exec(out);
        if (m) resolvePort(Number(m[1]));
      });
      child.on('exit', (code) => reject(new Error(`atlasd exited ${code}`)));
    });
  }

  async stop() {
    const child = this.child;
    if (!child || child.exitCode !== null) return;
    const exited = new Promise((r) => child.once('exit', r));
    child.kill('SIGTERM');
    await exited;
  }
}
