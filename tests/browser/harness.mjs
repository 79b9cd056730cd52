// What the browser tests share: steps that print TAP lines, vvrd started as
// a child with a token and its own event store, headless Chromium, a
// watchdog over the whole test, and time limits stretched for sanitizer
// builds (VVR_TEST_TIME_SCALE, from their test presets).
//
// VVR_WEB_DIR=web serves the viewer from that folder instead of the copy
// built into vvrd (for working on the viewer without rebuilding).
// CHROMIUM overrides /usr/bin/chromium.

import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import os from 'node:os';
import path from 'node:path';
import readline from 'node:readline';

export const TIME_SCALE = Math.max(1, Number(process.env.VVR_TEST_TIME_SCALE) || 1);
export const STARTUP_MS = 20_000 * TIME_SCALE;
export const STEP_MS = 15_000 * TIME_SCALE;
export const EXIT_MS = 2_000 * TIME_SCALE;
// The daemon runs with a token, as on a LAN; the page is opened with it once.
export const TOKEN = 'browser-test-token-0123456789';

export const seconds = (ms) => (ms / 1000).toFixed(1) + ' s';

// The promise's value, or null if it takes longer than `ms`.
export function within(promise, ms) {
    let timer;
    const late = new Promise((resolve) => { timer = setTimeout(() => resolve(null), ms); });
    return Promise.race([promise, late]).finally(() => clearTimeout(timer));
}

export function check(condition, message) {
    if (!condition) throw new Error(message);
}

const counts = { passed: 0, failed: 0 };

export async function step(name, body) {
    const t0 = Date.now();
    try {
        const note = await body();
        counts.passed++;
        console.log(`ok ${counts.passed} - ${name} (${seconds(Date.now() - t0)})${note ? ': ' + note : ''}`);
    } catch (e) {
        counts.failed++;
        console.log(`not ok ${counts.passed + counts.failed} - ${name} (${seconds(Date.now() - t0)})`);
        throw e;
    }
}

// ESM ignores NODE_PATH: resolve playwright-core next to this script.
function playwright() {
    try {
        return createRequire(import.meta.url)('playwright-core');
    } catch (e) {
        console.error(`cannot load playwright-core (${e.message}); run: npm ci --prefix tests/browser`);
        process.exit(2);
    }
}

// Headless Chromium and a page of `viewport`; noErrors(when) fails if the
// page logged an error (CSP violations included).
export async function chromiumPage(viewport) {
    const executablePath = process.env.CHROMIUM || '/usr/bin/chromium';
    const browser = await playwright().chromium.launch({
        executablePath,
        headless: true,
        args: ['--headless', '--no-sandbox', '--disable-gpu', '--no-first-run',
            '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    });
    const page = await browser.newPage({ viewport });
    const errors = [];
    page.on('console', (msg) => {
        if (msg.type() === 'error') errors.push(`console: ${msg.text()}`);
    });
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    const noErrors = (when) => {
        check(errors.length === 0, `the page logged errors ${when}:\n  ${errors.join('\n  ')}`);
    };
    return { browser, page, noErrors, version: `${executablePath} ${browser.version()}` };
}

// vvrd with `args` (a free port and the token added), the fake camera
// preloaded with `camera` as its settings. resolves to the daemon once it
// printed its URL.
export class Daemon {
    constructor(vvrdPath, fakeCameraLib, args, camera) {
        this.log = [];
        const all = ['--port', '0', ...args];
        if (process.env.VVR_WEB_DIR) all.push('--web-dir', path.resolve(process.env.VVR_WEB_DIR));
        const asan = process.env.ASAN_OPTIONS;
        // The daemon's event store in a folder of this run's own.
        this.stateDir = mkdtempSync(path.join(os.tmpdir(), 'vvr-browser-state-'));
        const env = {
            ...process.env,
            XDG_STATE_HOME: this.stateDir,
            VVR_TOKEN: TOKEN,
            LD_PRELOAD: fakeCameraLib,
            VVR_V4L2FAKE: camera,
            // ASan wants its runtime first in the preload order; the fake comes first here.
            ASAN_OPTIONS: (asan ? asan + ':' : '') + 'verify_asan_link_order=0',
        };
        this.proc = spawn(vvrdPath, all, { stdio: ['ignore', 'pipe', 'pipe'], env });
        this.exited = new Promise((resolve) => {
            this.proc.on('exit', (code, signal) => resolve({ code, signal }));
            // A binary that cannot start gives no 'exit'.
            this.proc.on('error', (error) => resolve({ code: null, signal: null, error }));
        });
        this.running = true;
        this.exited.then(() => { this.running = false; });
        readline.createInterface({ input: this.proc.stderr }).on('line', (line) => {
            this.log.push(line);
            if (this.log.length > 200) this.log.shift();
        });
        this.url = new Promise((resolve, reject) => {
            const timer = setTimeout(() => {
                reject(new Error(`vvrd printed no URL within ${seconds(STARTUP_MS)}`));
            }, STARTUP_MS);
            this.exited.then(({ code, signal, error }) => {
                clearTimeout(timer);
                reject(new Error(error ? `cannot start ${vvrdPath}: ${error.message}`
                    : `vvrd exited before listening (code ${code}, signal ${signal})`));
            });
            readline.createInterface({ input: this.proc.stdout }).once('line', (line) => {
                clearTimeout(timer);
                const url = line.trim();
                if (/^https?:\/\/\S+\/$/.test(url)) resolve(url);
                else reject(new Error(`vvrd's first line is not a URL: ${JSON.stringify(line)}`));
            });
        });
    }

    async kill() {
        if (this.running) {
            this.proc.kill('SIGKILL');
            await within(this.exited, EXIT_MS);
        }
        rmSync(this.stateDir, { recursive: true, force: true });
    }
}

// Runs `main` under a watchdog of `budgetMs` (scaled); prints the daemons'
// last log lines on a failure and a summary line; sets the exit code.
export async function run(name, budgetMs, daemons, main) {
    const started = Date.now();
    const budget = budgetMs * TIME_SCALE;
    const watchdog = setTimeout(() => {
        console.error(`the test ran over ${seconds(budget)}`);
        for (const d of daemons()) d.proc.kill('SIGKILL');
        process.exit(1);
    }, budget);
    try {
        await main();
    } catch (e) {
        console.error(`\nFAILED: ${e.message}`);
        for (const d of daemons()) {
            if (d.log.length) console.error(`\nvvrd's last log lines:\n${d.log.slice(-30).join('\n')}`);
        }
        process.exitCode = 1;
    } finally {
        clearTimeout(watchdog);
        for (const d of daemons()) await d.kill();
    }
    console.log(`${name}: ${counts.passed} passed, ${counts.failed} failed (${seconds(Date.now() - started)})`);
}
