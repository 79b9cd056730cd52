// Browser test of the viewer that vvrd serves: starts vvrd on a synthetic
// source, drives the page in headless Chromium (Debian's, through
// playwright-core) and checks that images stream, that dragging orbits the
// view, that the time labels show and move with the view, that a transfer function change reaches the server, that the "all"
// render mode animates the trace lines, that the page
// logs no errors (CSP violations included), that a camera which stops
// sending shows "No signal" (the fake V4L2 driver preloaded into vvrd) and
// that vvrd stops cleanly.
//
//   node viewer.test.mjs <path-to-vvrd> <artifact-dir> <path-to-libv4l2fake.so>
//
// VVR_WEB_DIR and CHROMIUM as in harness.mjs.

import { mkdirSync } from 'node:fs';
import http from 'node:http';
import path from 'node:path';

import { Daemon, EXIT_MS, STEP_MS, TIME_SCALE, TOKEN, check, chromiumPage, run, seconds, step, within }
    from './harness.mjs';

const [vvrdPath, artifactDir, fakeCameraLib] = process.argv.slice(2);
if (!vvrdPath || !artifactDir || !fakeCameraLib) {
    console.error('usage: node viewer.test.mjs <path-to-vvrd> <artifact-dir> <path-to-libv4l2fake.so>');
    process.exit(2);
}

let daemon = null;

// --- Page helpers ------------------------------------------------------

// A cheap fingerprint of the canvas pixels, and the fraction of them that
// differ from a fingerprint taken earlier (sampled on a grid).
async function canvasPixels(page) {
    return page.evaluate(() => {
        const canvas = document.getElementById('view');
        const data = canvas.getContext('2d').getImageData(0, 0, canvas.width, canvas.height).data;
        const samples = [];
        for (let i = 0; i < data.length; i += 4 * 97) samples.push(data[i], data[i + 1], data[i + 2]);
        return samples;
    });
}

function differingFraction(a, b) {
    if (a.length !== b.length) return 1;
    let differ = 0;
    for (let i = 0; i < a.length; i += 3) {
        const d = Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]);
        if (d > 24) differ++;
    }
    return differ / (a.length / 3);
}

const lastImage = (page) => page.evaluate(() => window.vvr && window.vvr.lastImage);

// Waits for a full-quality image newer than `afterSeq` whose metadata
// matches `want`: {azimuthAwayFrom, by} and/or {transferFunction}. (The page's
// CSP forbids eval, so the condition travels as data, not as code.)
// A drag as an operator's: press at (x, y), eight moves of (dx, dy) 40 ms apart, release.
async function drag(page, x, y, dx, dy) {
    await page.mouse.move(x, y);
    await page.mouse.down();
    for (let i = 1; i <= 8; i++) {
        await page.mouse.move(x + i * dx, y + i * dy);
        await page.waitForTimeout(40);
    }
    await page.mouse.up();
}

async function waitForImage(page, afterSeq, want, what) {
    try {
        await page.waitForFunction(([after, w]) => {
            const img = window.vvr && window.vvr.lastImage;
            if (!img || img.seq <= after || img.preview) return false;
            if (w.azimuthAwayFrom !== undefined && !(Math.abs(img.view.azimuth - w.azimuthAwayFrom) > w.by)) {
                return false;
            }
            if (w.transferFunction !== undefined && img.view.transfer_function !== w.transferFunction) {
                return false;
            }
            if (w.animated !== undefined && !(img.view.geometry && img.view.geometry.animate === w.animated)) {
                return false;
            }
            if (w.illustration !== undefined &&
                !(img.view.illustration && img.view.illustration.mode === w.illustration)) {
                return false;
            }
            return true;
        }, [afterSeq, want], { timeout: STEP_MS, polling: 100 });
    } catch {
        const img = await lastImage(page);
        throw new Error(`no image with ${what} within ${seconds(STEP_MS)}; last image: ${JSON.stringify(img)}`);
    }
    return lastImage(page);
}

// --- The test ----------------------------------------------------------

async function main() {
    mkdirSync(artifactDir, { recursive: true });
    let browser = null;
    try {
        let url;
        await step('vvrd starts and prints its URL', async () => {
            // A second source: a camera that sends 10 frames, then nothing (no
            // signal after 3 s, reopened, 10 frames, ...).
            daemon = new Daemon(vvrdPath, fakeCameraLib,
                ['--source', 'synthetic:left-box', '--source', 'cam=v4l2:/dev/video-fake0'],
                'width=320;height=240;fps=25;stall_after=10');
            url = await daemon.url;
            return url;
        });

        let page;
        let noErrors;
        await step('Chromium starts', async () => {
            let version;
            ({ browser, page, noErrors, version } = await chromiumPage({ width: 1280, height: 800 }));
            return version;
        });

        await step('the viewer loads, connects and shows updating images', async () => {
            const response = await page.goto(url + '?source=left-box&token=' + TOKEN, { waitUntil: 'load' });
            check(response && response.ok(), `GET ${url}: HTTP ${response && response.status()}`);
            const canvas = await page.$('canvas#view');
            check(canvas, 'the page has no <canvas id="view"> (is the built-in viewer a placeholder?)');
            await page.waitForFunction(
                () => document.body.dataset.connection === 'live' && Number(document.body.dataset.images) >= 2,
                null, { timeout: STEP_MS, polling: 100 },
            ).catch(async () => {
                const d = await page.evaluate(() => ({ ...document.body.dataset }));
                throw new Error(`not live with 2 images within ${seconds(STEP_MS)}: ${JSON.stringify(d)}`);
            });
            const first = Number(await page.evaluate(() => document.body.dataset.images));
            await page.waitForFunction(
                (n) => Number(document.body.dataset.images) > n, first, { timeout: STEP_MS, polling: 100 },
            ).catch(() => { throw new Error(`the image count stayed at ${first}`); });
            noErrors('while loading');
            const img = await lastImage(page);
            check(img && img.type === 'image' && img.source === 'left-box',
                `window.vvr.lastImage is not left-box image metadata: ${JSON.stringify(img)}`);
            return `${await page.evaluate(() => document.body.dataset.images)} images, seq ${img.seq}`;
        });

        await step('the token leaves the address bar and the viewer stays connected', async () => {
            const address = page.url();
            check(!address.includes(TOKEN) && !address.includes('token='),
                `the address bar still shows the token: ${address}`);
            const shown = Number(await page.evaluate(() => document.body.dataset.images));
            await page.waitForFunction(
                (n) => Number(document.body.dataset.images) > n, shown, { timeout: STEP_MS, polling: 100 },
            ).catch(() => { throw new Error(`no new image after the address changed (${shown})`); });
            return address;
        });

        await step('a page on another site cannot open the daemon\'s WebSocket', async () => {
            const port = new URL(url).port;
            const status = async () => {
                try {
                    const r = await fetch(`${url}api/status`, { headers: { Authorization: `Bearer ${TOKEN}` } });
                    return (await r.json()).server;
                } catch (e) {
                    throw new Error(`GET ${url}api/status: ${e.message} (${e.cause && e.cause.message})`);
                }
            };
            const before = await status();
            const evil = await browser.newPage();
            // Another site's page (served here from another port of this
            // machine: the browser's own rules keep public sites off loopback,
            // so only the daemon stands between a local page and it). It knows
            // the address and even the token, but it is not the daemon's origin.
            const page_html = `<!doctype html><script>
                const ws = new WebSocket('ws://127.0.0.1:${port}/ws?token=${TOKEN}', 'vvr.v1');
                ws.onopen = () => { document.title = 'open'; ws.send('{"type":"playback","action":"pause"}'); };
                ws.onclose = () => { if (document.title !== 'open') document.title = 'refused'; };
                </script>`;
            const site = http.createServer((req, res) => {
                res.writeHead(200, { 'content-type': 'text/html' });
                res.end(page_html);
            });
            await new Promise((resolve) => site.listen(0, '127.0.0.1', resolve));
            const evilUrl = `http://127.0.0.1:${site.address().port}/`;
            await evil.goto(evilUrl);
            await evil.waitForFunction(() => document.title === 'open' || document.title === 'refused',
                null, { timeout: STEP_MS, polling: 100 });
            const title = await evil.title();
            await evil.close();
            site.close();
            check(title === 'refused', `the other site's page opened the WebSocket (${title})`);
            const after = await status();
            check(after.rejected_origin === before.rejected_origin + 1,
                `the daemon did not refuse it by origin: ${JSON.stringify(after)}`);
            return `${evilUrl} refused, rejected_origin ${after.rejected_origin}`;
        });

        await step('dragging orbits the view', async () => {
            const before = await waitForImage(page, 0, {}, 'full quality');
            const pixels = await canvasPixels(page);
            const box = await page.locator('canvas#view').boundingBox();
            const x = box.x + box.width / 2;
            const y = box.y + box.height / 2;
            await drag(page, x, y, 15, 3);
            const released = (await lastImage(page)).seq;
            const az0 = before.view.azimuth;
            const after = await waitForImage(page, released,
                { azimuthAwayFrom: az0, by: 20 }, `an azimuth 20° away from ${az0}`);
            const diff = differingFraction(pixels, await canvasPixels(page));
            check(diff > 0.02, `the canvas barely changed after the drag (${(diff * 100).toFixed(1)}% of pixels)`);
            const deg = (x) => Number(x.toFixed(1));
            return `azimuth ${deg(az0)}° → ${deg(after.view.azimuth)}°, elevation ${deg(before.view.elevation)}° → ` +
                `${deg(after.view.elevation)}°, ${(diff * 100).toFixed(0)}% of pixels changed`;
        });

        await step('time labels show beside the horseshoe and move when the view orbits', async () => {
            // The labels shown, and where the image's metadata puts them on the canvas.
            const readLabels = () => page.evaluate(() => {
                const canvas = document.getElementById('view');
                const c = canvas.getBoundingClientRect();
                const img = window.vvr.lastImage;
                const scale = Math.min(c.width / img.width, c.height / img.height);
                const left = c.left + (c.width - img.width * scale) / 2;
                const top = c.top + (c.height - img.height * scale) / 2;
                const shown = Array.from(document.querySelectorAll('#labels .time-label')).map((n) => {
                    const a = n.getBoundingClientRect();  // the anchor: an empty box
                    const t = n.querySelector('.text');
                    const r = t.getBoundingClientRect();
                    const style = getComputedStyle(t);
                    return {
                        text: t.textContent, frame: Number(n.dataset.frame), side: n.dataset.side,
                        x: a.left, y: a.top, box: { left: r.left, top: r.top, right: r.right, bottom: r.bottom },
                        width: r.width, height: r.height,
                        onCanvas: r.right > c.left && r.left < c.right && r.bottom > c.top && r.top < c.bottom,
                        visible: style.visibility === 'visible' && style.display !== 'none',
                        outlined: style.textShadow !== 'none', fontPx: parseFloat(style.fontSize),
                    };
                });
                const expected = (img.labels || []).map((l) => ({
                    frame: l.frame, text: l.text, side: l.side, x: left + l.x * scale, y: top + l.y * scale,
                }));
                return { seq: img.seq, azimuth: img.view.azimuth, shown, expected };
            });
            const checkShown = (labels, when) => {
                check(labels.shown.length > 0, `no time labels ${when}`);
                check(labels.shown.length === labels.expected.length,
                    `${labels.shown.length} labels shown, the image has ${labels.expected.length} ${when}`);
                labels.shown.forEach((l, i) => {
                    const e = labels.expected[i];
                    check(/^(\d{2}|\d+:\d{2}):\d{2}\.\d$/.test(l.text), `label "${l.text}" is not media time ${when}`);
                    check(l.text === e.text && l.frame === e.frame, `label ${i} is ${l.text}, the image says ${e.text} ${when}`);
                    check(l.visible && l.onCanvas && l.width > 10 && l.height >= 10,
                        `label ${l.text} is not visible on the image ${when}: ${JSON.stringify(l)}`);
                    check(l.outlined && l.fontPx >= 10, `label ${l.text} has no outline or is tiny ${when}`);
                    check(Math.abs(l.x - e.x) < 1.5 && Math.abs(l.y - e.y) < 1.5,
                        `label ${l.text} anchored at (${l.x}, ${l.y}), the image says (${e.x}, ${e.y}) ${when}`);
                    // The text beside its anchor, on the side the image names.
                    const b = l.box;
                    const gap = { below: b.top - l.y, above: l.y - b.bottom, right: b.left - l.x, left: l.x - b.right }[e.side];
                    check(l.side === e.side && gap >= 0 && gap < l.fontPx,
                        `label ${l.text} is not ${e.side} its anchor ${when}: ${JSON.stringify(l)}`);
                });
            };
            const before = await waitForImage(page, 0, {}, 'full quality');
            const first = await readLabels();
            checkShown(first, 'before the orbit');
            const box = await page.locator('canvas#view').boundingBox();
            const x = box.x + box.width / 2;
            const y = box.y + box.height / 2;
            await drag(page, x, y, -15, 0);
            const released = (await lastImage(page)).seq;
            await waitForImage(page, released, { azimuthAwayFrom: before.view.azimuth, by: 20 },
                `an azimuth 20° away from ${before.view.azimuth}`);
            const second = await readLabels();
            checkShown(second, 'after the orbit');
            // The labels of the brick boundaries shown before and after moved on
            // the screen. (The newest frame's label is another frame's by now.)
            let moved = 0;
            let matched = 0;
            for (const a of first.shown) {
                const b = second.shown.find((l) => l.frame === a.frame);
                if (!b) continue;
                matched++;
                moved = Math.max(moved, Math.hypot(b.x - a.x, b.y - a.y));
            }
            check(matched > 0, 'no frame is labelled both before and after the orbit');
            check(moved > 15, `the labels stayed put when the view orbited (${moved.toFixed(1)} px)`);
            return `${first.shown.map((l) => l.text).join(', ')} → ${second.shown.map((l) => l.text).join(', ')}; ` +
                `moved ${moved.toFixed(0)} px`;
        });

        await step('the events panel lists the left-box figure\'s entry with its thumbnail and marks it on the strips and the horseshoe', async () => {
            // The figure comes in at 4.2 s of the scene and is tracked 0.6 s later.
            await page.waitForFunction(() => document.querySelector('#event-list li[data-type="entered"]'),
                null, { timeout: 30000 * TIME_SCALE });
            const panel = await page.$eval('#events', (section) => ({
                hidden: section.hidden,
                items: [...section.querySelectorAll('#event-list li')].map((li) => ({
                    type: li.dataset.type,
                    time: li.querySelector('time').textContent,
                    thumbnail: li.querySelector('img') ? li.querySelector('img').src : null,
                })),
            }));
            check(!panel.hidden, 'the events panel is hidden although it lists events');
            const entered = panel.items.find((i) => i.type === 'entered');
            check(entered.thumbnail && entered.thumbnail.includes('/api/events/'),
                `the entered event has no thumbnail: ${JSON.stringify(entered)}`);
            await page.waitForFunction(() => {
                const img = document.querySelector('#event-list li[data-type="entered"] img');
                return img && img.complete && img.naturalWidth > 0;
            }, null, { timeout: 15000 * TIME_SCALE });
            // An entry shows on the strip while it is in the window (the scene loops every 40 s),
            // and on the horseshoe at its place: over the image, where the daemon projected it.
            await page.waitForFunction(() => document.querySelector('#timeline .marker[data-type="entered"]') &&
                document.querySelector('.event-marker[data-type="entered"]'),
                null, { timeout: 45000 * TIME_SCALE });
            const marker = await page.evaluate(() => {
                const m = document.querySelector('.event-marker[data-type="entered"]');
                const box = m.getBoundingClientRect();
                const view = document.getElementById('view').getBoundingClientRect();
                return {
                    id: m.dataset.id, title: m.title,
                    x: box.x + box.width / 2, y: box.y + box.height / 2, view: { x: view.x, y: view.y, w: view.width, h: view.height },
                    icon: getComputedStyle(m, '::after').content,
                };
            });
            check(marker.x >= marker.view.x && marker.x <= marker.view.x + marker.view.w &&
                marker.y >= marker.view.y && marker.y <= marker.view.y + marker.view.h,
                `the entered marker is off the image: ${JSON.stringify(marker)}`);
            check(marker.title.startsWith('entered'), `the marker is titled "${marker.title}"`);
            check(marker.icon && marker.icon !== 'none', `the marker has no icon (${marker.icon})`);
            // The scene is a file to the viewer: the strip over its whole duration marks it too,
            // with the window shown as a band.
            await page.waitForFunction(() => {
                const all = document.getElementById('timeline-all');
                return !all.hidden && all.querySelector('.marker[data-type="entered"]') && all.querySelector('.window');
            }, null, { timeout: 15000 * TIME_SCALE });
            // A click on the marker highlights the event in the list.
            await page.click(`.event-marker[data-id="${marker.id}"]`);
            const highlighted = await page.$eval('#event-list', (list) =>
                [...list.querySelectorAll('li.highlight')].map((li) => li.dataset.id));
            check(highlighted.includes(marker.id), `a click on the marker highlights ${JSON.stringify(highlighted)}`);
            return panel.items.map((i) => `${i.type} ${i.time}`).join(', ') + `; marker ${marker.icon}`;
        });

        await step('a drag that starts on an event marker orbits the view', async () => {
            const before = await waitForImage(page, 0, {}, 'full quality');
            // The markers are drawn anew with each image: the centre of the one shown now.
            const centre = await page.evaluate(() => {
                const m = document.querySelector('.event-marker');
                if (!m) return null;
                const r = m.getBoundingClientRect();
                return { x: r.left + r.width / 2, y: r.top + r.height / 2 };
            });
            check(centre !== null, 'no event marker on the horseshoe');
            const { x, y } = centre;
            await drag(page, x, y, 15, 0);
            const after = await waitForImage(page, (await lastImage(page)).seq,
                { azimuthAwayFrom: before.view.azimuth, by: 20 }, `an azimuth 20° away from ${before.view.azimuth}`);
            return `azimuth ${before.view.azimuth}° → ${after.view.azimuth}°`;
        });

        await step('the legend names the object field\'s colours and Masks shows the mask tuner', async () => {
            await waitForImage(page, 0, {}, 'full quality');
            const legend = await page.$eval('#legend', (l) => ({
                hidden: l.hidden,
                items: [...l.querySelectorAll('li')].filter((i) => !i.hidden).map((i) => i.textContent.trim()),
            }));
            check(!legend.hidden, 'the legend is hidden for the object field');
            check(legend.items.length === 2, `the legend shows ${JSON.stringify(legend.items)}`);
            await page.check('#masks');
            await page.waitForFunction(() => {
                const img = document.getElementById('mask-view');
                return !img.hidden && img.naturalWidth > 0;
            }, null, { timeout: 15000 });
            const size = await page.$eval('#mask-view', (i) => `${i.naturalWidth}x${i.naturalHeight}`);
            await page.uncheck('#masks');
            check(await page.$eval('#mask-view', (i) => i.hidden), 'the mask view stays after Masks is off');
            return `legend: ${legend.items.join(', ')}; mask view ${size}`;
        });

        await step('choosing the grey transfer function re-renders in grey', async () => {
            const before = await waitForImage(page, 0, {}, 'full quality');
            check(before.view.transfer_function !== 'grey',
                `the transfer function is already grey: ${JSON.stringify(before.view)}`);
            const pixels = await canvasPixels(page);
            await page.selectOption('#tf', 'grey');
            const after = await waitForImage(page, before.seq,
                { transferFunction: 'grey' }, 'transfer_function "grey"');
            const diff = differingFraction(pixels, await canvasPixels(page));
            check(diff > 0.02, `the canvas barely changed with grey (${(diff * 100).toFixed(1)}% of pixels)`);
            const shown = await page.$eval('#tf', (s) => s.value);
            check(shown === 'grey', `the menu shows "${shown}" after the change`);
            check(await page.$eval('#legend', (l) => l.hidden), 'the legend stays with grey colours');
            return `${before.view.transfer_function} → ${after.view.transfer_function}, ` +
                `${(diff * 100).toFixed(0)}% of pixels changed`;
        });

        await step('render mode "all" draws flow geometry and animates the trace lines', async () => {
            const before = await waitForImage(page, 0, {}, 'full quality');
            await page.selectOption('#span', 'all');
            const first = await waitForImage(page, before.seq, { animated: true }, 'animated trace lines');
            const g = first.view.geometry;
            check(first.view.span === 'dynamic' && g.glyphs && g.streamline_steps > 0 && g.trace_texture,
                `mode "all" gave ${JSON.stringify(first.view)}`);
            // Images keep coming with the animation, whatever the ring does.
            const later = await waitForImage(page, first.seq + 2, { animated: true }, 'more animated images');
            const shown = await page.$eval('#span', (s) => s.value);
            check(shown === 'all', `the menu shows "${shown}" after the change`);
            check(await page.$eval('#animate', (c) => c.checked), 'the Animate box is not ticked');
            return `${later.seq - first.seq} images since the first animated one`;
        });

        await step('the Surface menu draws the iso-surface toon shaded and outlined', async () => {
            const before = await waitForImage(page, 0, {}, 'full quality');
            const pixels = await canvasPixels(page);
            await page.selectOption('#illustration', 'toon+silhouette');
            const after = await waitForImage(page, before.seq, { illustration: 'toon+silhouette' },
                'illustration "toon+silhouette"');
            const diff = differingFraction(pixels, await canvasPixels(page));
            check(diff > 0.01, `the canvas barely changed (${(diff * 100).toFixed(1)}% of pixels)`);
            const shown = await page.$eval('#illustration', (s) => s.value);
            check(shown === 'toon+silhouette', `the menu shows "${shown}" after the change`);
            return `iso ${after.view.illustration.iso}, ${(diff * 100).toFixed(0)}% of pixels changed`;
        });

        await step('screenshot and no page errors', async () => {
            const img = await lastImage(page);
            await waitForImage(page, img.seq, {}, 'full quality');
            // The status line refreshes every second; let it catch up with the image.
            await page.waitForTimeout(1100);
            const file = path.join(artifactDir, 'viewer.png');
            await page.screenshot({ path: file });
            noErrors('during the test');
            return file;
        });

        await step('a camera that stops sending shows "No signal"', async () => {
            await page.selectOption('#source', 'cam');
            await page.waitForFunction(() => {
                const title = document.getElementById('overlay-title');
                const badge = document.getElementById('source-state');
                return !document.getElementById('overlay').hidden && title.textContent === 'No signal' &&
                    !badge.hidden && badge.textContent === 'no signal';
            }, null, { timeout: STEP_MS, polling: 100 }).catch(async () => {
                const shown = await page.evaluate(() => ({
                    overlay: document.getElementById('overlay-title').textContent,
                    badge: document.getElementById('source-state').textContent,
                    status: window.vvr && window.vvr.status,
                }));
                throw new Error(`no "No signal" within ${seconds(STEP_MS)}: ${JSON.stringify(shown)}`);
            });
            const detail = await page.$eval('#overlay-detail', (p) => p.textContent);
            check(detail.includes('v4l2:/dev/video-fake0: no frame for 3.0 s'),
                `the overlay does not give the reason: "${detail}"`);
            const file = path.join(artifactDir, 'no-signal.png');
            await page.screenshot({ path: file });
            noErrors('showing no signal');
            return `"${detail}"`;
        });

        await step('vvrd stops on SIGTERM with code 0 and the viewer notices', async () => {
            const t0 = Date.now();
            daemon.proc.kill('SIGTERM');
            const result = await within(daemon.exited, EXIT_MS);
            check(result, `vvrd still runs ${seconds(EXIT_MS)} after SIGTERM`);
            check(result.code === 0, `vvrd exited with code ${result.code}, signal ${result.signal}`);
            const took = Date.now() - t0;
            // Its failed reconnects log errors from here on; those are expected.
            await page.waitForFunction(
                () => document.body.dataset.connection === 'reconnecting', null, { timeout: 5000, polling: 100 },
            ).catch(async () => {
                const c = await page.evaluate(() => document.body.dataset.connection);
                throw new Error(`the viewer says "${c}" after vvrd stopped, not "reconnecting"`);
            });
            return `exited in ${took} ms`;
        });
    } finally {
        if (browser) await browser.close().catch(() => {});
    }
}

await run('browser viewer', 55_000, () => (daemon ? [daemon] : []), main);
