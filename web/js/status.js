// What the page tells of the link and the source: the header's connection,
// source picker, source state and stream figures, and the overlay and toast
// over the stage.
import { el } from './dom.js';
import { sourceId, state } from './state.js';
import { formatMs, setText } from './util.js';

const TOAST_MS = 4000;

const SOURCE_STATES = {
    streaming: { text: 'streaming', cls: 'streaming' },
    paused: { text: 'paused', cls: 'paused' },
    starting: { text: 'starting', cls: 'notice' },
    reconnecting: { text: 'reconnecting', cls: 'alert' },
    'no-signal': { text: 'no signal', cls: 'alert' },
    ended: { text: 'ended', cls: 'notice' },
    error: { text: 'no signal', cls: 'alert' },
};

// After each change of state.connection.
export function showConnection() {
    el.body.dataset.connection = state.connection;
    updateConnectionText();
    updateOverlay();
}

export function updateConnectionText() {
    let text = state.connection;
    if (state.retryTimer && (state.connection === 'reconnecting' || state.connection === 'error')) {
        const s = Math.max(1, Math.ceil((state.retryAt - Date.now()) / 1000));
        text = state.connection === 'error' ? `error · retry in ${s} s` : `reconnecting in ${s} s`;
    }
    setText(el.connText, text);
}

export function setSources(list) {
    state.sources = list.map((s) => (typeof s === 'string' ? { id: s } : s));
    const ids = state.sources.map((s) => s.id);
    if (state.source && !ids.includes(state.source)) state.source = '';
    const select = el.sourceSelect;
    const current = Array.from(select.options).map((o) => o.value);
    if (current.join('\n') !== ids.join('\n')) {
        select.replaceChildren(...state.sources.map((s) => {
            const option = document.createElement('option');
            option.value = s.id;
            option.textContent = s.id;
            if (s.input) option.title = s.input;
            return option;
        }));
    }
    select.hidden = ids.length < 2;
    el.sourceName.hidden = ids.length >= 2;
    // With several sources, / is the wall.
    el.toWall.hidden = ids.length < 2;
    showSource();
}

export function showSource() {
    const id = sourceId();
    if (el.sourceSelect.value !== id && id) el.sourceSelect.value = id;
    setText(el.sourceName, id);
    const info = state.sources.find((s) => s.id === id);
    el.sourceName.title = info && info.input ? info.input : '';
}

export function updateRates() {
    const now = Date.now();
    const times = state.drawTimes;
    let ips = 0;
    if (times.length >= 2 && now - times[times.length - 1] < 3000) {
        ips = (times.length - 1) / ((times[times.length - 1] - times[0]) / 1000);
    }
    setText(el.ips, times.length ? ips.toFixed(1) : '–');
    // A paused source re-renders old frames: capture-to-display means nothing then.
    const streaming = !state.status || state.status.state === 'streaming';
    setText(el.latency, streaming ? formatMs(state.latencyMs) : '–');
}

export function updateSourceState() {
    const s = state.status && state.status.state;
    const badge = el.sourceState;
    if (!s || state.connection !== 'live') {
        badge.hidden = true;
        return;
    }
    let look = SOURCE_STATES[s] || { text: s, cls: 'alert' };
    // The past of a recorded camera, not what it sees now.
    if (state.status.playback && state.status.playback.review && ['streaming', 'paused', 'ended', 'starting'].includes(s)) {
        look = { text: s === 'streaming' ? 'review' : 'review · ' + look.text, cls: 'paused' };
    }
    badge.hidden = false;
    badge.className = 'badge ' + look.cls;
    setText(badge, look.text);
    badge.title = state.status.reason || '';
}

export function updateOverlay() {
    let title = '';
    let detail = '';
    let cls = '';
    const status = state.status;
    if (state.connection === 'connecting' && state.lost) {
        // Between retries: keep the message up instead of flickering.
        title = 'Connection lost';
        detail = 'Reconnecting to vvrd…';
        cls = 'notice';
    } else if (state.connection === 'connecting') {
        title = state.haveImage ? '' : 'Connecting…';
    } else if (state.connection === 'reconnecting') {
        title = 'Connection lost';
        const s = Math.max(1, Math.ceil((state.retryAt - Date.now()) / 1000));
        detail = `Reconnecting to vvrd in ${s} s${state.connectionDetail ? ' · ' + state.connectionDetail : ''}`;
        cls = 'notice';
    } else if (state.connection === 'error') {
        title = 'Error';
        detail = state.connectionDetail;
        cls = 'alert';
    } else if (state.connection === 'live' && status) {
        if (status.state === 'error' || status.state === 'no-signal') {
            title = 'No signal';
            detail = status.reason || `${status.input || 'the source'} delivers no frames`;
            cls = 'alert';
        } else if (status.state === 'reconnecting') {
            title = 'Source reconnecting';
            detail = status.reason || '';
            cls = 'alert';
        } else if (status.state === 'ended') {
            title = 'Ended';
            detail = status.reason || 'the source has no more frames';
            cls = 'notice';
        } else if (status.state === 'starting') {
            title = 'Starting…';
            detail = status.reason || '';
        } else if (!state.haveImage) {
            title = 'Waiting for the first image…';
        }
    }
    el.overlay.hidden = !title;
    el.overlay.className = 'overlay' + (cls ? ' ' + cls : '');
    setText(el.overlayTitle, title);
    setText(el.overlayDetail, detail);
    el.overlayDetail.hidden = !detail;
    el.canvas.classList.toggle('stale', Boolean(title) && state.haveImage);
    updateSourceState();
}

export function showToast(text) {
    setText(el.toast, text);
    el.toast.hidden = false;
    clearTimeout(state.toastTimer);
    state.toastTimer = setTimeout(() => { el.toast.hidden = true; }, TOAST_MS);
}
