// The vvr.v1 WebSocket: connecting (to the source shown), reconnecting with
// backoff, noticing a dead link, and parsing and sending messages.
//
// The server sends JSON text messages (README, "WebSocket protocol vvr.v1"):
// hello first, status every second, image (always followed by its JPEG as a
// binary message), event, ack (a playback ack carries the new status) and
// error (one for /source: the server closes the socket next). The page sends
// view, render and playback control messages.
import { RETRY_MIN_MS, sourceId, state, token, withToken } from './state.js';

const RETRY_MAX_MS = 8000;
const STALE_SOCKET_MS = 6000;     // status comes every second; silence means a dead link

// What the view shown does with the sources, connection changes and messages.
const handlers = {
    sources: () => {},                  // (list) from /api/sources
    connection: () => {},               // state.connection / connectionDetail changed
    hello: () => {},                    // (msg)
    status: () => {},                   // (status, authoritative)
    image: () => {},                    // (meta, blob, generation)
    event: () => {},                    // (msg)
    error: () => {},                    // (msg)
};

export function listen(callbacks) {
    Object.assign(handlers, callbacks);
}

export function setConnection(connection, detail = '') {
    state.connection = connection;
    state.connectionDetail = detail;
    handlers.connection();
}

// The daemon's sources (/api/sources), or null when it cannot say.
export async function fetchSources() {
    try {
        const response = await fetch(withToken('/api/sources'), { cache: 'no-store' });
        if (!response.ok) return null;
        const list = await response.json();
        return Array.isArray(list) ? list : null;
    } catch {
        return null;  // the daemon may be down; the WebSocket retry loop reports that
    }
}

export async function loadSources() {
    const list = await fetchSources();
    if (list) handlers.sources(list);
}

export function connect() {
    clearTimeout(state.retryTimer);
    state.retryTimer = 0;
    const generation = ++state.generation;
    state.pendingMeta = null;
    state.queued = null;
    state.sourceError = '';
    setConnection('connecting');

    // Without a source the server picks its first one; name it when we know it.
    const id = sourceId();
    let query = id ? '?source=' + encodeURIComponent(id) : '';
    if (token) query += (query ? '&' : '?') + 'token=' + encodeURIComponent(token);
    const scheme = location.protocol === 'https:' ? 'wss://' : 'ws://';
    let ws;
    try {
        ws = new WebSocket(scheme + location.host + '/ws' + query, 'vvr.v1');
    } catch (e) {
        scheduleReconnect('error', String(e.message || e));
        return;
    }
    ws.binaryType = 'blob';
    state.ws = ws;
    state.lastMessageAt = Date.now();

    const current = () => generation === state.generation;
    ws.onmessage = (ev) => {
        if (!current()) return;
        state.lastMessageAt = Date.now();
        onMessage(ev.data, generation);
    };
    ws.onclose = (ev) => {
        if (!current()) return;
        state.ws = null;
        if (state.sourceError) {
            scheduleReconnect('error', state.sourceError);
        } else {
            scheduleReconnect('reconnecting',
                ev.code === 1000 || ev.code === 1005 || ev.code === 1006 ? '' : `closed (${ev.code})`);
        }
    };
    // onerror is always followed by onclose, which does the work.
    ws.onerror = () => {};
}

export function scheduleReconnect(connection, detail) {
    state.lost = true;
    const delay = state.retryDelay;
    state.retryDelay = Math.min(RETRY_MAX_MS, state.retryDelay * 2);
    state.retryAt = Date.now() + delay;
    clearTimeout(state.retryTimer);
    state.retryTimer = setTimeout(async () => {
        // The daemon may have come back with other sources.
        await loadSources();
        connect();
    }, delay);
    setConnection(connection, detail);
}

export function dropSocket() {
    const ws = state.ws;
    state.ws = null;
    state.generation++;
    if (ws) ws.close();
}

// A link that went quiet (a half-open TCP connection) never closes by itself.
export function checkLink() {
    if (state.ws && state.connection === 'live' && Date.now() - state.lastMessageAt > STALE_SOCKET_MS) {
        dropSocket();
        scheduleReconnect('reconnecting', 'no data from vvrd');
    }
}

export function send(message) {
    if (!state.ws || state.ws.readyState !== WebSocket.OPEN) return false;
    state.ws.send(JSON.stringify(message));
    return true;
}

function onMessage(data, generation) {
    if (typeof data !== 'string') {
        // The JPEG of the image whose metadata came just before.
        const meta = state.pendingMeta;
        state.pendingMeta = null;
        if (meta) handlers.image(meta, data, generation);
        return;
    }
    let msg;
    try {
        msg = JSON.parse(data);
    } catch {
        return;
    }
    switch (msg.type) {
        case 'hello':
            // The link works: the next loss starts the backoff afresh.
            state.retryDelay = RETRY_MIN_MS;
            state.lost = false;
            handlers.hello(msg);
            break;
        case 'status':
            handlers.status(msg, false);
            break;
        case 'image':
            state.pendingMeta = msg;
            break;
        case 'ack':
            if (msg.of === 'playback' && msg.status) handlers.status(msg.status, true);
            break;
        case 'event':
            handlers.event(msg);
            break;
        case 'error':
            // An unknown source: the server closes the socket next.
            if (msg.field === '/source') state.sourceError = msg.message || 'unknown source';
            handlers.error(msg);
            break;
        default:
            break;
    }
}
