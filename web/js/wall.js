// The wall: every source as a tile (tile.js), over one WebSocket (/ws/wall)
// that sends each source's status every second and its tile only when it
// changed. A tile opens the source's view (/?source=ID); the browser's Back
// returns. Arrow keys move between tiles, Enter opens one.
import { $ } from './dom.js';
import { RETRY_MIN_MS, state, token } from './state.js';
import { setText } from './util.js';
import { Tile } from './tile.js';

const RETRY_MAX_MS = 8000;
const STALE_SOCKET_MS = 6000;
const TILE_ASPECT = 4 / 3;

const wall = { tiles: new Map(), order: [], ws: null, pending: null, parts: [], retry: RETRY_MIN_MS,
    lastMessageAt: 0, tilesShown: 0 };
let grid;

// The column count that gives the largest tiles of 4:3 pictures in the window.
function layout() {
    const n = Math.max(1, wall.order.length);
    const w = grid.clientWidth || window.innerWidth;
    const h = grid.clientHeight || window.innerHeight;
    // A tile's name, rates and events take about 8 lines of type and gaps.
    const text = 8 * parseFloat(getComputedStyle(document.documentElement).fontSize);
    const gap = 12;
    let best = 1;
    let bestSize = 0;
    for (let cols = 1; cols <= n; cols++) {
        const rows = Math.ceil(n / cols);
        const size = Math.min(w / cols - gap, (h / rows - gap - text) * TILE_ASPECT);
        if (size > bestSize) {
            bestSize = size;
            best = cols;
        }
    }
    grid.style.setProperty('--cols', String(best));
    grid.style.setProperty('--tile-w', `${Math.max(120, Math.floor(bestSize))}px`);
    grid.style.setProperty('--rows', String(Math.ceil(n / best)));
}

function build(sources) {
    wall.tiles.clear();
    wall.order = [];
    for (const s of sources) {
        if (!s || typeof s.id !== 'string') continue;
        const tile = new Tile(s);
        wall.tiles.set(s.id, tile);
        wall.order.push(tile);
    }
    grid.replaceChildren(...wall.order.map((t) => t.root));
    grid.dataset.count = String(wall.order.length);
    layout();
}

function onText(msg) {
    switch (msg.type) {
        case 'wall':
            wall.retry = RETRY_MIN_MS;
            if (Array.isArray(msg.sources)) build(msg.sources);
            setConnection('live');
            break;
        case 'status': {
            const t = wall.tiles.get(msg.id);
            if (t) t.update(msg);
            break;
        }
        case 'tile':
            if (wall.tiles.has(msg.source)) {
                wall.pending = msg;
                wall.parts = [];
            }
            break;
        default:
            break;  // events: the next status carries their summary
    }
}

function onBinary(blob) {
    if (!wall.pending) return;
    wall.parts.push(blob);
    if (wall.parts.length < 2) return;
    const meta = wall.pending;
    wall.pending = null;
    const t = wall.tiles.get(meta.source);
    if (t) t.show(meta, wall.parts[0], wall.parts[1]);
    document.body.dataset.tiles = String(++wall.tilesShown);
}

function setConnection(c, detail = '') {
    document.body.dataset.connection = c;
    setText($('wall-conn-text'), detail ? `${c}: ${detail}` : c);
}

function connect() {
    const scheme = location.protocol === 'https:' ? 'wss://' : 'ws://';
    const query = token ? '?token=' + encodeURIComponent(token) : '';
    let ws;
    try {
        ws = new WebSocket(scheme + location.host + '/ws/wall' + query, 'vvr.v1');
    } catch (e) {
        reconnect(String(e.message || e));
        return;
    }
    wall.ws = ws;
    wall.lastMessageAt = Date.now();
    ws.binaryType = 'blob';
    ws.onmessage = (ev) => {
        if (ws !== wall.ws) return;
        wall.lastMessageAt = Date.now();
        if (typeof ev.data !== 'string') {
            onBinary(ev.data);
            return;
        }
        try {
            onText(JSON.parse(ev.data));
        } catch {
            // not JSON: ignored
        }
    };
    ws.onclose = () => {
        if (ws === wall.ws) reconnect('');
    };
    ws.onerror = () => {};
}

function reconnect(detail) {
    wall.ws = null;
    wall.pending = null;
    setConnection('reconnecting', detail);
    const delay = wall.retry;
    wall.retry = Math.min(RETRY_MAX_MS, wall.retry * 2);
    setTimeout(connect, delay);
}

// Arrow keys move the focus across the grid; Enter follows the tile's link.
function onKey(ev) {
    const i = wall.order.findIndex((t) => t.root === document.activeElement);
    const cols = Number(grid.style.getPropertyValue('--cols')) || 1;
    const step = { ArrowLeft: -1, ArrowRight: 1, ArrowUp: -cols, ArrowDown: cols }[ev.key];
    if (step === undefined || wall.order.length === 0) return;
    ev.preventDefault();
    const next = i < 0 ? 0 : Math.min(wall.order.length - 1, Math.max(0, i + step));
    wall.order[next].root.focus();
}

export function startWall(sources) {
    document.body.dataset.view = 'wall';
    document.title = 'vvr wall';
    grid = $('wall-grid');
    $('wall').hidden = false;
    build(sources);
    window.addEventListener('resize', layout);
    window.addEventListener('keydown', onKey);
    setInterval(() => {
        // A link that went quiet never closes by itself.
        if (wall.ws && Date.now() - wall.lastMessageAt > STALE_SOCKET_MS) {
            const ws = wall.ws;
            wall.ws = null;
            ws.close();
            reconnect('no data from vvrd');
        }
    }, 1000);
    state.connection = 'connecting';
    connect();
}
