// The page's shared state: the access token taken from the address, the
// state every module reads and writes, and the hooks the browser test reads.

export const DEFAULT_VIEW = { azimuth: 0, elevation: 30, distance: 0 };
export const LOCAL_WINS_MS = 1500;   // our own change beats older server state this long
export const RETRY_MIN_MS = 500;

const params = new URLSearchParams(location.search);
export const token = params.get('token');
if (token) {
    // The token stays in this page (and the daemon's cookie), not in the
    // address bar, history or a bookmark someone else might see.
    params.delete('token');
    const rest = params.toString();
    history.replaceState(history.state, '', location.pathname + (rest ? '?' + rest : '') + location.hash);
}

export function withToken(path) {
    if (!token) return path;
    return path + (path.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token);
}

export const state = {
    sources: [],                // [{id, input, ...}] from /api/sources or hello
    source: params.get('source') || '',
    ws: null,
    generation: 0,              // bumps per socket so late events of old ones are ignored
    connection: 'connecting',
    connectionDetail: '',
    lost: false,                // a connection dropped and none has come back yet
    retryDelay: RETRY_MIN_MS,
    retryTimer: 0,
    retryAt: 0,
    lastMessageAt: 0,
    sourceError: '',            // the server refused the source we asked for
    pendingMeta: null,          // image metadata waiting for its JPEG
    decoding: false,
    queued: null,               // newest image waiting while one decodes
    images: 0,
    haveImage: false,           // the canvas shows an image of the current source
    drawTimes: [],
    latencyMs: null,
    status: null,
    view: { ...DEFAULT_VIEW },
    viewLockedUntil: 0,
    drag: null,
    wheelTimer: 0,
    viewTimer: 0,
    viewSentAt: 0,
    viewDirty: false,
    viewInteractive: false,
    pendingRender: new Map(),   // control key -> {value, at}: sent, not yet seen back
    scrubbing: false,
    seekTarget: null,           // {position, at}
    playbackLockedUntil: 0,
    toastTimer: 0,
};

// The source shown: the one asked for, else the server's first.
export function sourceId() {
    return state.source || (state.sources[0] && state.sources[0].id) || '';
}

// Test and debugging hooks: the browser test reads these.
export const hooks = { lastImage: null, lastStatus: null, hello: null, state };
window.vvr = hooks;
