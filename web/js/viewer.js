// The single-source view: the source's images on the canvas with their time
// labels and event markers over it, and the reactions to its messages; it
// starts the camera, controls, replay, mask tuner and event strips with it.
import { adoptView, initCamera } from './camera.js';
import { initControls, reflectRender } from './controls.js';
import { el } from './dom.js';
import { EVENT_TYPES, chooseEvent, eventTime, eventsById, eventsSource, loadEvents, onEvent,
    onEventsChanged } from './events.js';
import { initMasks } from './masks.js';
import { checkLink, connect, dropSocket, listen, setConnection } from './protocol.js';
import { initReplay, updateReplay } from './replay.js';
import { RETRY_MIN_MS, hooks, state } from './state.js';
import { setSources, showConnection, showSource, showToast, updateConnectionText, updateOverlay,
    updateRates, updateSourceState } from './status.js';
import { drawTimeline } from './timeline.js';
import { formatMs, setText } from './util.js';

let ctx = null;

function onHello(msg) {
    hooks.hello = msg;
    if (Array.isArray(msg.sources)) {
        const known = new Map(state.sources.map((s) => [s.id, s]));
        setSources(msg.sources.map((id) => known.get(id) || { id }));
    }
    if (msg.source) state.source = msg.source;
    showSource();
    if (state.source && state.source !== eventsSource) loadEvents(state.source);
    if (msg.view) {
        state.pendingRender.clear();
        adoptView(msg.view, true);
        reflectRender(msg.view);
    }
    setConnection('live');
    if (msg.status) onStatus(msg.status, true);
}

function onError(msg) {
    const field = typeof msg.field === 'string' ? msg.field.replace(/^\//, '') : '';
    showToast((field ? field + ': ' : '') + (msg.message || 'error'));
}

function onStatus(status, authoritative = false) {
    state.status = status;
    hooks.lastStatus = status;
    el.body.dataset.sourceState = status.state || '';
    updateSourceState();
    setText(el.drops, status.dropped === undefined ? '–' : String(status.dropped));
    updateReplay(status, authoritative);
    updateOverlay();
}

function switchSource(id) {
    if (id === state.source && state.ws) return;
    state.source = id;
    state.lost = false;
    const url = new URL(location.href);
    url.searchParams.set('source', id);
    history.replaceState(null, '', url);
    dropSocket();
    state.retryDelay = RETRY_MIN_MS;
    state.status = null;
    state.drawTimes = [];
    state.latencyMs = null;
    // Another camera's picture under this one's name would mislead.
    ctx.clearRect(0, 0, el.canvas.width, el.canvas.height);
    el.labels.replaceChildren();
    state.haveImage = false;
    hooks.lastImage = null;
    showSource();
    connect();
}

function queueImage(meta, blob, generation) {
    if (state.decoding) {
        // Only the newest waits: a slow screen skips images instead of lagging.
        state.queued = { meta, blob, generation };
        return;
    }
    decode(meta, blob, generation);
}

// The image's time labels as elements over the canvas, so the text stays
// crisp at any zoom: x/y are pixels of the image, which the canvas shows
// scaled to fit (object-fit: contain) and centred.
function drawLabels(meta) {
    const labels = Array.isArray(meta.labels) ? meta.labels : [];
    const w = meta.width || el.canvas.width;
    const h = meta.height || el.canvas.height;
    const cw = el.canvas.clientWidth;
    const ch = el.canvas.clientHeight;
    const scale = Math.min(cw / w, ch / h);
    const left = (cw - w * scale) / 2;
    const top = (ch - h * scale) / 2;
    const px = Math.max(10, (meta.label_px || 12) * scale);
    el.labels.style.setProperty('--label-px', `${px.toFixed(1)}px`);
    el.labels.style.setProperty('--label-gap', `${(px * 0.35).toFixed(1)}px`);
    // A dot at the anchor; the text on the label's side of it (beside the volume).
    const nodes = labels.map((l) => {
        const node = document.createElement('div');
        node.className = 'time-label';
        node.dataset.frame = String(l.frame);
        node.dataset.side = ['above', 'left', 'right'].includes(l.side) ? l.side : 'below';
        node.style.left = `${(left + l.x * scale).toFixed(1)}px`;
        node.style.top = `${(top + l.y * scale).toFixed(1)}px`;
        const text = document.createElement('span');
        text.className = 'text';
        text.textContent = l.text;
        node.append(text);
        return node;
    });
    // Event markers: each event's place in the volume (its box's centre at
    // its start frame), a ring in its type's colour with its icon.
    const markers = Array.isArray(meta.markers) ? meta.markers : [];
    for (const m of markers) {
        if (!m || typeof m.id !== 'string' || !EVENT_TYPES.includes(m.type) ||
            !Number.isFinite(m.x) || !Number.isFinite(m.y)) continue;
        const node = document.createElement('button');
        node.type = 'button';
        node.className = 'event-marker';
        node.dataset.type = m.type;
        node.dataset.id = m.id;
        node.style.left = `${(left + m.x * scale).toFixed(1)}px`;
        node.style.top = `${(top + m.y * scale).toFixed(1)}px`;
        const e = eventsById.get(m.id);
        node.title = e ? `${e.type.replace('_', ' ')} at ${eventTime(e)}` : m.type.replace('_', ' ');
        node.setAttribute('aria-label', node.title);
        node.addEventListener('click', () => {
            const known = eventsById.get(m.id);
            if (known) chooseEvent(known);
        });
        nodes.push(node);
    }
    el.labels.replaceChildren(...nodes);
}

async function decode(meta, blob, generation) {
    state.decoding = true;
    try {
        const bitmap = await createImageBitmap(blob);
        if (generation === state.generation) draw(meta, bitmap);
        bitmap.close();
    } catch (e) {
        console.warn('vvr: cannot decode image', meta.seq, e);
    } finally {
        state.decoding = false;
        const next = state.queued;
        state.queued = null;
        if (next) decode(next.meta, next.blob, next.generation);
    }
}

function draw(meta, bitmap) {
    const canvas = el.canvas;
    if (canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
        canvas.width = bitmap.width;
        canvas.height = bitmap.height;
    }
    ctx.drawImage(bitmap, 0, 0);
    drawLabels(meta);
    const now = Date.now();
    // Letterbox in the render's own background colour, so the image has no visible edge.
    if (state.images % 64 === 0) {
        const [r, g, b] = ctx.getImageData(0, 0, 1, 1).data;
        el.stage.style.backgroundColor = `rgb(${r}, ${g}, ${b})`;
    }
    state.images++;
    state.haveImage = true;
    el.body.dataset.images = String(state.images);
    hooks.lastImage = meta;
    drawTimeline();
    state.latencyMs = typeof meta.capture_ms === 'number' ? now - meta.capture_ms : null;
    state.drawTimes.push(now);
    while (state.drawTimes.length > 0 && now - state.drawTimes[0] > 3000) state.drawTimes.shift();

    if (Array.isArray(meta.frames) && meta.frames.length === 2) {
        const [first, end] = meta.frames;
        setText(el.frames, end > first ? `${first}–${end - 1}` : String(first));
    }
    setText(el.brick, meta.brick === undefined ? '–' : String(meta.brick) + (meta.growing ? '+' : ''));
    el.brick.title = meta.growing ? 'the newest brick, still growing' : '';
    setText(el.render, formatMs(meta.render_ms));
    updateRates();
    if (meta.view) {
        adoptView(meta.view, false);
        reflectRender(meta.view);
    }
    updateOverlay();
}

// Takes the page's controls and the protocol's messages; the caller connects.
export function startViewer() {
    ctx = el.canvas.getContext('2d');
    listen({
        sources: setSources,
        connection: showConnection,
        hello: onHello,
        status: onStatus,
        image: queueImage,
        event: onEvent,
        error: onError,
    });
    onEventsChanged(drawTimeline);
    new ResizeObserver(() => {
        if (hooks.lastImage) drawLabels(hooks.lastImage);
    }).observe(el.canvas);
    initCamera();
    initControls();
    initMasks();
    initReplay();
    el.sourceSelect.addEventListener('change', () => switchSource(el.sourceSelect.value));

    setInterval(() => {
        updateRates();
        if (state.retryTimer) {
            updateConnectionText();
            updateOverlay();
        }
        checkLink();
    }, 250);
}
