// Browser test of the wall that vvrd serves at / with several sources: four
// synthetic scenes and a camera (the fake V4L2 driver, preloaded) that sends
// 10 frames and then nothing. Checks that every tile shows images that
// update, that the camera's tile says "No signal" with the reason, that the
// fall scene's tile stands out while the figure lies, that the arrow keys
// move between tiles, that a click opens the source's viewer and Back
// returns, that the tiles fit a wall screen and a laptop, and that the page
// logs no errors. Screenshots go to the artifact folder.
//
//   node wall.test.mjs <path-to-vvrd> <artifact-dir> <path-to-libv4l2fake.so>
//
// VVR_WEB_DIR and CHROMIUM as in harness.mjs.

import { mkdirSync, writeFileSync } from 'node:fs';
import path from 'node:path';

import { Daemon, STEP_MS, TIME_SCALE, TOKEN, check, chromiumPage, run, step } from './harness.mjs';

const [vvrdPath, artifactDir, fakeCameraLib] = process.argv.slice(2);
if (!vvrdPath || !artifactDir || !fakeCameraLib) {
    console.error('usage: node wall.test.mjs <path-to-vvrd> <artifact-dir> <path-to-libv4l2fake.so>');
    process.exit(2);
}

// Small scenes beside the fall at its own size: five sources on two cores.
const SOURCES = ['fall=synthetic:fall', 'box=synthetic:left-box?width=192&height=144',
    'bag=synthetic:left-bag?width=192&height=144', 'crowd=synthetic:crowd-start?width=192&height=144',
    'cam=v4l2:/dev/video-fake0'];
const IDS = SOURCES.map((s) => s.split('=')[0]);
const SCENES = IDS.filter((id) => id !== 'cam');

let daemon = null;

const tileCounts = (page) => page.evaluate(() => Object.fromEntries(
    [...document.querySelectorAll('.tile')].map((t) => [t.dataset.source, Number(t.dataset.tiles)])));

async function main() {
    mkdirSync(artifactDir, { recursive: true });
    let browser = null;
    try {
        let url;
        await step('vvrd starts with five sources', async () => {
            const config = path.join(artifactDir, 'wall.json');
            writeFileSync(config, JSON.stringify({ stream: { tile_hz: 2 } }));
            daemon = new Daemon(vvrdPath, fakeCameraLib,
                ['--config', config, ...SOURCES.flatMap((s) => ['--source', s])],
                'width=320;height=240;fps=25;stall_after=10');
            url = await daemon.url;
            return url;
        });

        let page;
        let noErrors;
        await step('Chromium starts', async () => {
            let version;
            ({ browser, page, noErrors, version } = await chromiumPage({ width: 1920, height: 1080 }));
            return version;
        });

        await step('/ shows a tile per source, each with images that update', async () => {
            const response = await page.goto(url + '?token=' + TOKEN, { waitUntil: 'load' });
            check(response && response.ok(), `GET ${url}: HTTP ${response && response.status()}`);
            await page.waitForFunction(() => document.body.dataset.view === 'wall', null,
                { timeout: STEP_MS }).catch(() => { throw new Error('the page did not show the wall'); });
            const shown = await page.$$eval('.tile', (tiles) => tiles.map((t) => t.dataset.source));
            check(JSON.stringify(shown) === JSON.stringify(IDS), `tiles ${JSON.stringify(shown)}, not ${IDS}`);
            const wantUpdates = async (after) => page.waitForFunction(([ids, before]) => ids.every((id) => {
                const t = document.querySelector(`.tile[data-source="${id}"]`);
                const c = t && t.querySelector('.tile-horseshoe');
                return t && Number(t.dataset.tiles) > (before[id] || 0) && !c.hidden && c.width === 400;
            }), [SCENES, after], { timeout: 2 * STEP_MS, polling: 200 }).catch(async () => {
                throw new Error(`not every scene's tile updated: ${JSON.stringify(await tileCounts(page))}`);
            });
            await wantUpdates({});
            const first = await tileCounts(page);
            await wantUpdates(first);
            noErrors('on the wall');
            return JSON.stringify(await tileCounts(page));
        });

        await step('the camera that stopped sending says "No signal" on its tile', async () => {
            await page.waitForFunction(() => {
                const t = document.querySelector('.tile[data-source="cam"]');
                return t && t.dataset.state === 'no-signal' && !t.querySelector('.tile-overlay').hidden;
            }, null, { timeout: 2 * STEP_MS, polling: 200 }).catch(async () => {
                const state = await page.$eval('.tile[data-source="cam"]', (t) => t.dataset.state);
                throw new Error(`the camera's tile is "${state}", not no-signal`);
            });
            const title = await page.$eval('.tile[data-source="cam"] .overlay-title', (p) => p.textContent);
            const detail = await page.$eval('.tile[data-source="cam"] .overlay-detail', (p) => p.textContent);
            check(title === 'No signal', `overlay "${title}"`);
            check(detail.includes('v4l2:/dev/video-fake0: no frame for'), `the reason is missing: "${detail}"`);
            return `"${detail}"`;
        });

        await step('the fall scene\'s tile stands out while the fall is open', async () => {
            await page.waitForFunction(() => {
                const t = document.querySelector('.tile[data-source="fall"]');
                return t && t.classList.contains('alert') && !t.querySelector('.tile-alert').hidden;
            }, null, { timeout: 45_000 * TIME_SCALE, polling: 200 }).catch(async () => {
                const chips = await page.$eval('.tile[data-source="fall"] .tile-events',
                    (u) => [...u.children].map((c) => c.title));
                throw new Error(`no alert on the fall's tile; its events: ${JSON.stringify(chips)}`);
            });
            const text = await page.$eval('.tile[data-source="fall"] .tile-alert', (p) => p.textContent);
            // The bag scene's bag becomes abandoned 30 s after it is left; the
            // other scenes have neither a fall nor an abandoned object.
            const alerts = await page.$$eval('.tile.alert', (t) => t.map((x) => x.dataset.source));
            const wrong = alerts.filter((id) => !['fall', 'bag'].includes(id));
            check(wrong.length === 0, `tiles without a fall or an abandoned object stand out: ${wrong}`);
            await page.screenshot({ path: path.join(artifactDir, 'wall-1920x1080.png') });
            return `"${text}"`;
        });

        await step('the tiles fit a wall screen and a laptop', async () => {
            const fits = () => page.evaluate(() => [...document.querySelectorAll('.tile')].every((t) => {
                const r = t.getBoundingClientRect();
                return r.left >= 0 && r.top >= 0 && r.right <= innerWidth + 1 && r.bottom <= innerHeight + 1 &&
                    r.width > 200;
            }));
            check(await fits(), 'a tile leaves the 1920x1080 window or is tiny');
            await page.setViewportSize({ width: 1366, height: 768 });
            await page.waitForTimeout(300);
            check(await fits(), 'a tile leaves the 1366x768 window or is tiny');
            const cols = await page.$eval('#wall-grid', (g) => g.style.getPropertyValue('--cols'));
            await page.screenshot({ path: path.join(artifactDir, 'wall-1366x768.png') });
            return `${cols} columns at 1366x768`;
        });

        await step('the arrow keys move between tiles', async () => {
            await page.focus('.tile[data-source="fall"]');
            await page.keyboard.press('ArrowRight');
            const focused = await page.evaluate(() => document.activeElement.dataset.source);
            check(focused === 'box', `ArrowRight focused ${focused}, not box`);
            return 'fall → box';
        });

        await step('a click opens the source\'s viewer and Back returns to the wall', async () => {
            await page.click('.tile[data-source="bag"]');
            await page.waitForFunction(() => document.body.dataset.view !== 'wall' &&
                document.body.dataset.connection === 'live' && Number(document.body.dataset.images) >= 1,
            null, { timeout: STEP_MS, polling: 100 }).catch(() => { throw new Error('no viewer of bag'); });
            const address = new URL(page.url());
            check(address.searchParams.get('source') === 'bag', `the viewer is at ${page.url()}`);
            const img = await page.evaluate(() => window.vvr && window.vvr.lastImage);
            check(img && img.source === 'bag', `the viewer shows ${img && img.source}`);
            await page.goBack();
            await page.waitForFunction(() => document.body.dataset.view === 'wall' &&
                document.querySelectorAll('.tile').length === 5 && Number(document.body.dataset.tiles) >= 1,
            null, { timeout: STEP_MS, polling: 100 }).catch(() => { throw new Error('Back did not return to the wall'); });
            noErrors('opening a source and going back');
            return `${address.pathname}${address.search} and back`;
        });
    } finally {
        if (browser) await browser.close().catch(() => {});
    }
}

await run('browser wall', 120_000, () => (daemon ? [daemon] : []), main);
