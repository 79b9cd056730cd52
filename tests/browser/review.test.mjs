// Browser test of a recorded camera's review in the viewer: vvrd records an
// RTSP camera (GStreamer's RTSP server on loopback, its moving test picture)
// in 1 s segments; the replay bar spans the recording by wall clock with Live
// lit; moving the slider reviews the past (the bar's time follows the review,
// play and speed appear, Live goes dark); pausing holds it; Live returns.
//
//   node review.test.mjs <path-to-vvrd> <artifact-dir> <path-to-libv4l2fake.so>
//
// VVR_WEB_DIR and CHROMIUM as in harness.mjs.

import { spawn } from 'node:child_process';
import { mkdirSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import readline from 'node:readline';
import { fileURLToPath } from 'node:url';

import { Daemon, STEP_MS, TIME_SCALE, TOKEN, check, chromiumPage, run, seconds, step, within }
    from './harness.mjs';

const [vvrdPath, artifactDir, fakeCameraLib] = process.argv.slice(2);
if (!vvrdPath || !artifactDir || !fakeCameraLib) {
    console.error('usage: node review.test.mjs <path-to-vvrd> <artifact-dir> <path-to-libv4l2fake.so>');
    process.exit(2);
}
const here = path.dirname(fileURLToPath(import.meta.url));
const rtspScript = path.join(here, '..', 'common', 'rtsp_server.py');

let daemon = null;
let camera = null;

function freePort() {
    return new Promise((resolve, reject) => {
        const s = net.createServer();
        s.once('error', reject);
        s.listen(0, '127.0.0.1', () => {
            const { port } = s.address();
            s.close(() => resolve(port));
        });
    });
}

// GStreamer's RTSP server with its test picture; resolves once it listens.
async function startCamera() {
    const port = await freePort();
    const proc = spawn('/usr/bin/python3', [rtspScript, String(port), 'pattern:ball', '--fps', '25'],
        { stdio: ['ignore', 'pipe', 'inherit'], env: { ...process.env, LD_PRELOAD: '' } });
    const ready = new Promise((resolve) => {
        readline.createInterface({ input: proc.stdout }).on('line', (line) => {
            if (line.trim() === 'ready') resolve(true);
        });
        proc.on('exit', () => resolve(false));
    });
    check(await within(ready, STEP_MS), 'the RTSP server did not say ready');
    return { proc, url: `rtsp://127.0.0.1:${port}/scene` };
}

async function api(base, target) {
    const r = await fetch(base + target.replace(/^\//, ''), { headers: { Authorization: `Bearer ${TOKEN}` } });
    check(r.ok, `GET ${target}: HTTP ${r.status}`);
    return r.json();
}

const bar = (page) => page.evaluate(() => {
    const $ = (id) => document.getElementById(id);
    return {
        hidden: $('replay').hidden,
        mode: $('replay').dataset.mode,
        pos: $('time-pos').textContent,
        end: $('time-dur').textContent,
        value: Number($('scrub').value),
        min: Number($('scrub').min),
        max: Number($('scrub').max),
        playHidden: $('play').hidden,
        playLabel: $('play').getAttribute('aria-label'),
        speedHidden: $('speed-field').hidden,
        liveHidden: $('live').hidden,
        livePressed: $('live').getAttribute('aria-pressed'),
        liveDisabled: $('live').disabled,
        badge: $('source-state').textContent,
    };
});

async function waitForBar(page, predicate, what) {
    const deadline = Date.now() + STEP_MS;
    let last;
    while (Date.now() < deadline) {
        last = await bar(page);
        if (predicate(last)) return last;
        await page.waitForTimeout(100);
    }
    throw new Error(`${what} within ${seconds(STEP_MS)}: ${JSON.stringify(last)}`);
}

const CLOCK = /^(\S+ )?\d\d:\d\d:\d\d$/;

async function main() {
    mkdirSync(artifactDir, { recursive: true });
    const work = mkdtempSync(path.join(os.tmpdir(), 'vvr-review-'));
    let browser = null;
    try {
        await step('an RTSP camera serves its test picture', async () => {
            camera = await startCamera();
            return camera.url;
        });

        let url;
        await step('vvrd records the camera in 1 s segments', async () => {
            const config = {
                sources: [{ id: 'cam', input: camera.url, record: { enabled: true, segment_s: 1 } }],
                recordings: { dir: path.join(work, 'rec') },
                pipeline: { brick_seconds: 1 },
                render: { width: 480, height: 360, bricks: 3 },
            };
            writeFileSync(path.join(work, 'vvrd.json'), JSON.stringify(config));
            daemon = new Daemon(vvrdPath, fakeCameraLib, ['--config', path.join(work, 'vvrd.json')], '');
            url = await daemon.url;
            const deadline = Date.now() + 40_000 * TIME_SCALE;
            let rec = null;
            while (Date.now() < deadline) {
                const st = await api(url, '/api/status');
                rec = st.sources[0].recording;
                if (rec && rec.segments >= 6) break;
                await new Promise((r) => setTimeout(r, 250));
            }
            check(rec && rec.segments >= 6, `no 6 s of recording: ${JSON.stringify(rec)}`);
            return `${rec.segments} segments, ${rec.disk_bytes} bytes`;
        });

        let page;
        let noErrors;
        await step('Chromium starts', async () => {
            let version;
            ({ browser, page, noErrors, version } = await chromiumPage({ width: 1280, height: 800 }));
            return version;
        });

        await step('the bar of a recorded camera spans its recording by wall clock, Live lit', async () => {
            const response = await page.goto(url + '?source=cam&token=' + TOKEN, { waitUntil: 'load' });
            check(response && response.ok(), `GET ${url}: HTTP ${response && response.status()}`);
            const b = await waitForBar(page, (x) => !x.hidden && x.mode === 'recorded', 'no recorded bar');
            check(b.pos === 'Live', `the position says ${b.pos}, not Live`);
            check(CLOCK.test(b.end), `the end is not a clock time: ${b.end}`);
            check(b.max - b.min >= 5000, `the slider spans ${b.max - b.min} ms, not the recording`);
            check(b.playHidden && b.speedHidden, 'play and speed show for a live camera');
            check(!b.liveHidden && b.livePressed === 'true' && b.liveDisabled, 'Live is not lit');
            noErrors('while loading');
            return `${b.min}..${b.max}, ends ${b.end}`;
        });

        let target;
        await step('moving the slider reviews the past; play, speed and a dark Live appear', async () => {
            const b = await bar(page);
            target = b.min + 2500;
            await page.evaluate((t) => {
                const s = document.getElementById('scrub');
                s.value = String(t);
                s.dispatchEvent(new Event('input'));
                s.dispatchEvent(new Event('change'));
            }, target);
            const r = await waitForBar(page, (x) => x.mode === 'review' && Math.abs(x.value - target) < 2000,
                'no review at the time asked for');
            check(CLOCK.test(r.pos), `the position is not a clock time: ${r.pos}`);
            check(!r.playHidden && !r.speedHidden, 'play and speed hidden in a review');
            check(r.livePressed === 'false' && !r.liveDisabled, 'Live still lit in a review');
            // The image is the past: its newest frame near the target, far from now.
            await page.waitForFunction((t) => {
                const img = window.vvr && window.vvr.lastImage;
                return img && Math.abs(img.media_time_s * 1000 - t) < 2500;
            }, target, { timeout: STEP_MS, polling: 100 }).catch(async () => {
                const img = await page.evaluate(() => window.vvr && window.vvr.lastImage);
                throw new Error(`the image shows ${img && img.media_time_s * 1000}, not about ${target}`);
            });
            const held = await waitForBar(page,
                (x) => x.mode === 'review' && CLOCK.test(x.pos) && x.badge === 'review',
                'the position and the badge do not follow the review');
            await page.screenshot({ path: path.join(artifactDir, 'review-past.png') });
            return `at ${held.pos}`;
        });

        await step('pause holds the review', async () => {
            await page.click('#play');
            await waitForBar(page, (x) => x.playLabel === 'Resume replay', 'not paused');
            // Frames read before the pause still reach the ring; then it holds.
            await page.waitForTimeout(1000 * TIME_SCALE);
            const p = await bar(page);
            await page.waitForTimeout(1500);
            const later = await bar(page);
            check(later.value === p.value, `the review moved while paused: ${p.value} → ${later.value}`);
            return `held at ${later.pos}`;
        });

        await step('Live returns to the live picture', async () => {
            await page.click('#live');
            const b = await waitForBar(page, (x) => x.mode === 'recorded' && x.pos === 'Live', 'not live again');
            check(b.badge === 'streaming', `the badge says ${b.badge} when live`);
            const img = await page.evaluate(() => window.vvr && window.vvr.lastImage);
            const st = await api(url, '/api/status');
            check(st.sources[0].playback.paused === false, 'the live source was paused');
            await page.screenshot({ path: path.join(artifactDir, 'review.png') });
            noErrors('during the test');
            return `live, newest frame ${img && img.media_time_s}`;
        });
    } finally {
        if (browser) await browser.close();
        if (camera) camera.proc.kill('SIGTERM');
        rmSync(work, { recursive: true, force: true });
    }
}

await run('review', 150_000, () => (daemon ? [daemon] : []), main);
