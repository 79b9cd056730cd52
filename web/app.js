// vvr viewer: shows the live space-time volume that vvrd renders and streams
// over the vvr.v1 WebSocket, and sends the operator's view, render and replay
// changes back. Plain script, no build step; the server's CSP allows only
// same-origin scripts, styles and WebSockets.
'use strict';

(() => {
    const DEFAULT_VIEW = { azimuth: 0, elevation: 30, distance: 0 };
    const DEG_PER_PX = 0.4;
    const ELEVATION_MIN = -85;
    const ELEVATION_MAX = 89;
    const DISTANCE_MIN = 0.25;
    const DISTANCE_MAX = 10000;
    const ZOOM_STEP = 1.1;
    const VIEW_INTERVAL_MS = 50;      // at most 20 view messages a second
    const WHEEL_SETTLE_MS = 250;      // wheel pause that counts as "released"
    const LOCAL_WINS_MS = 1500;       // our own change beats older server state this long
    const RETRY_MIN_MS = 500;
    const RETRY_MAX_MS = 8000;
    const STALE_SOCKET_MS = 6000;     // status comes every second; silence means a dead link
    const TOAST_MS = 4000;
    const STREAMLINE_STEPS = 30;

    const $ = (id) => document.getElementById(id);
    const el = {
        body: document.body,
        connText: $('conn-text'),
        sourceSelect: $('source'),
        sourceName: $('source-name'),
        sourceState: $('source-state'),
        ips: $('m-ips'),
        latency: $('m-latency'),
        drops: $('m-drops'),
        frames: $('m-frames'),
        brick: $('m-brick'),
        render: $('m-render'),
        stage: $('stage'),
        canvas: $('view'),
        labels: $('labels'),
        overlay: $('overlay'),
        overlayTitle: $('overlay-title'),
        overlayDetail: $('overlay-detail'),
        toast: $('toast'),
        replay: $('replay'),
        play: $('play'),
        playIcon: $('play-icon'),
        scrub: $('scrub'),
        timePos: $('time-pos'),
        timeDur: $('time-dur'),
        speed: $('speed'),
        layout: $('layout'),
        field: $('field'),
        tf: $('tf'),
        span: $('span'),
        illustration: $('illustration'),
        glyphs: $('glyphs'),
        streamlines: $('streamlines'),
        animate: $('animate'),
    };
    const ctx = el.canvas.getContext('2d');

    const params = new URLSearchParams(location.search);
    const token = params.get('token');
    if (token) {
        // The token stays in this page (and the daemon's cookie), not in the
        // address bar, history or a bookmark someone else might see.
        params.delete('token');
        const rest = params.toString();
        history.replaceState(history.state, '', location.pathname + (rest ? '?' + rest : '') + location.hash);
    }

    const state = {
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

    // Test and debugging hooks: the browser test reads these.
    const hooks = { lastImage: null, lastStatus: null, hello: null, state };
    window.vvr = hooks;

    // --- Small helpers -------------------------------------------------

    const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));
    // Azimuth into [-180, 180) so it never leaves the server's [-360, 360].
    const wrapAzimuth = (a) => ((((a + 180) % 360) + 360) % 360) - 180;
    const round = (x, digits) => Number(x.toFixed(digits));

    function mmss(seconds) {
        if (!Number.isFinite(seconds) || seconds < 0) return '--:--';
        const s = Math.floor(seconds);
        const m = Math.floor(s / 60);
        return String(m).padStart(2, '0') + ':' + String(s % 60).padStart(2, '0');
    }

    function formatMs(ms) {
        if (ms === null || !Number.isFinite(ms)) return '–';
        if (ms >= 10000) return (ms / 1000).toFixed(1) + ' s';
        return Math.max(0, Math.round(ms)) + ' ms';
    }

    function setText(node, text) {
        if (node.textContent !== text) node.textContent = text;
    }

    function withToken(path) {
        if (!token) return path;
        return path + (path.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token);
    }

    // --- Connection ----------------------------------------------------

    function setConnection(connection, detail = '') {
        state.connection = connection;
        state.connectionDetail = detail;
        el.body.dataset.connection = connection;
        updateConnectionText();
        updateOverlay();
    }

    function updateConnectionText() {
        let text = state.connection;
        if (state.retryTimer && (state.connection === 'reconnecting' || state.connection === 'error')) {
            const s = Math.max(1, Math.ceil((state.retryAt - Date.now()) / 1000));
            text = state.connection === 'error' ? `error · retry in ${s} s` : `reconnecting in ${s} s`;
        }
        setText(el.connText, text);
    }

    async function loadSources() {
        try {
            const response = await fetch(withToken('/api/sources'), { cache: 'no-store' });
            if (!response.ok) return;
            const list = await response.json();
            if (Array.isArray(list)) setSources(list);
        } catch {
            // The daemon may be down; the WebSocket retry loop reports that.
        }
    }

    function setSources(list) {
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
        showSource();
    }

    function showSource() {
        const id = state.source || (state.sources[0] && state.sources[0].id) || '';
        if (el.sourceSelect.value !== id && id) el.sourceSelect.value = id;
        setText(el.sourceName, id);
        const info = state.sources.find((s) => s.id === id);
        el.sourceName.title = info && info.input ? info.input : '';
    }

    function connect() {
        clearTimeout(state.retryTimer);
        state.retryTimer = 0;
        const generation = ++state.generation;
        state.pendingMeta = null;
        state.queued = null;
        state.sourceError = '';
        setConnection('connecting');

        // Without a source the server picks its first one; name it when we know it.
        const id = state.source || (state.sources[0] && state.sources[0].id) || '';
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

    function scheduleReconnect(connection, detail) {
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

    function dropSocket() {
        const ws = state.ws;
        state.ws = null;
        state.generation++;
        if (ws) ws.close();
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

    function send(message) {
        if (!state.ws || state.ws.readyState !== WebSocket.OPEN) return false;
        state.ws.send(JSON.stringify(message));
        return true;
    }

    // --- Incoming messages ---------------------------------------------

    function onMessage(data, generation) {
        if (typeof data !== 'string') {
            // The JPEG of the image whose metadata came just before.
            const meta = state.pendingMeta;
            state.pendingMeta = null;
            if (meta) queueImage(meta, data, generation);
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
                onHello(msg);
                break;
            case 'status':
                onStatus(msg);
                break;
            case 'image':
                state.pendingMeta = msg;
                break;
            case 'ack':
                if (msg.of === 'playback' && msg.status) onStatus(msg.status, true);
                break;
            case 'event':
                onEvent(msg);
                break;
            case 'error':
                onError(msg);
                break;
            default:
                break;
        }
    }

    // Events of the source shown: its history from /api/events, then each
    // change as the WebSocket tells it, the newest listed, markers on the strip
    // for those in the window shown; a click seeks a replay to just after one.
    const EVENT_TYPES = ['entered', 'left_scene', 'stopped', 'left_behind', 'abandoned', 'removed',
        'fell', 'scene_empty'];
    const eventsById = new Map();
    let eventsSource = '';

    function validEvent(e) {
        return e && typeof e.id === 'string' && EVENT_TYPES.includes(e.type) &&
            Number.isFinite(e.start_s) && Number.isFinite(e.first_frame);
    }

    function onEvent(msg) {
        if (!validEvent(msg.event) || msg.event.source !== state.source) return;
        eventsById.set(msg.event.id, msg.event);
        renderEvents();
    }

    function loadEvents(id) {
        eventsById.clear();
        eventsSource = id;
        renderEvents();
        fetch(withToken('/api/events?limit=50&source=' + encodeURIComponent(id)))
            .then((r) => (r.ok ? r.json() : null))
            .then((page) => {
                if (!page || !Array.isArray(page.events) || eventsSource !== id) return;
                for (const e of page.events) {
                    if (validEvent(e) && !eventsById.has(e.id)) eventsById.set(e.id, e);
                }
                renderEvents();
            })
            .catch(() => {});
    }

    function eventTime(e) {
        if (typeof e.wall_start === 'string') {
            const d = new Date(e.wall_start);
            if (!Number.isNaN(d.getTime())) return d.toLocaleTimeString();
        }
        return mmss(e.start_s);
    }

    function renderEvents() {
        const section = document.getElementById('events');
        const list = document.getElementById('event-list');
        const shown = [...eventsById.values()].sort((a, b) => b.start_s - a.start_s).slice(0, 20);
        section.hidden = shown.length === 0;
        list.replaceChildren(...shown.map((e) => {
            const li = document.createElement('li');
            li.dataset.type = e.type;
            li.dataset.id = e.id;
            li.title = `${e.type} at ${eventTime(e)}` + (e.end_s === null ? ' (open)' : '');
            if (e.type !== 'scene_empty') {
                const img = document.createElement('img');
                img.alt = '';
                img.loading = 'lazy';
                img.src = withToken('/api/events/' + encodeURIComponent(e.id) + '/thumbnail.jpg');
                li.append(img);
            }
            const kind = document.createElement('span');
            kind.className = 'kind';
            kind.textContent = e.type.replace('_', ' ');
            const time = document.createElement('time');
            time.textContent = eventTime(e);
            li.append(kind, time);
            li.addEventListener('click', () => chooseEvent(e));
            return li;
        }));
        drawTimeline();
    }

    function stripMarker(e, fraction) {
        const m = document.createElement('span');
        m.className = 'marker';
        m.dataset.type = e.type;
        m.dataset.id = e.id;
        m.style.left = `${(100 * Math.min(1, Math.max(0, fraction))).toFixed(2)}%`;
        m.title = `${e.type.replace('_', ' ')} at ${eventTime(e)}`;
        m.addEventListener('click', () => chooseEvent(e));
        return m;
    }

    // Two strips: the window shown, and for a file its whole duration with the
    // window shown as a band; both by media time (a stream started by a seek
    // numbers its frames afresh, its times go on).
    function drawTimeline() {
        const strip = document.getElementById('timeline');
        const whole = document.getElementById('timeline-all');
        const meta = hooks.lastImage;
        const status = hooks.lastStatus;
        const frames = meta && meta.frames;
        const events = [...eventsById.values()];
        const haveWindow = Array.isArray(frames) && frames.length === 2 && frames[1] > frames[0] &&
            Number.isFinite(meta.media_time_s) && status && status.fps > 0;
        // The window ends at its newest frame's time and spans its frames.
        const end = haveWindow ? meta.media_time_s + 1 / status.fps : 0;
        const start = haveWindow ? Math.max(0, end - (frames[1] - frames[0]) / status.fps) : 0;
        if (haveWindow && end > start) {
            strip.replaceChildren(...events
                .filter((e) => e.start_s >= start && e.start_s < end)
                .map((e) => stripMarker(e, (e.start_s - start) / (end - start))));
        } else {
            strip.replaceChildren();
        }
        const duration = status && status.playback && status.playback.seekable &&
            status.playback.duration_s;
        if (!(typeof duration === 'number' && duration > 0)) {
            whole.hidden = true;
            whole.replaceChildren();
            return;
        }
        whole.hidden = false;
        const nodes = events.map((e) => stripMarker(e, e.start_s / duration));
        if (haveWindow) {
            const band = document.createElement('span');
            band.className = 'window';
            band.style.left = `${(100 * Math.min(1, start / duration)).toFixed(2)}%`;
            band.style.width = `${(100 * Math.max(0, Math.min(1, end / duration) - Math.min(1, start / duration))).toFixed(2)}%`;
            nodes.unshift(band);
        }
        whole.replaceChildren(...nodes);
    }

    function chooseEvent(e) {
        for (const other of document.querySelectorAll('#event-list li.highlight, .event-marker.highlight')) {
            other.classList.remove('highlight');
        }
        for (const node of document.querySelectorAll('#event-list li, .event-marker')) {
            if (node.dataset.id === e.id) node.classList.add('highlight');
        }
        const status = hooks.lastStatus;
        if (status && status.playback && status.playback.seekable) {
            // The window then ends just after the event.
            send({ type: 'playback', action: 'seek', position_s: round(e.start_s + 1, 2) });
        }
    }

    function onHello(msg) {
        hooks.hello = msg;
        state.retryDelay = RETRY_MIN_MS;
        state.lost = false;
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
        const text = (field ? field + ': ' : '') + (msg.message || 'error');
        // An unknown source: the server closes the socket next.
        if (msg.field === '/source') state.sourceError = msg.message || 'unknown source';
        showToast(text);
    }

    function onStatus(status, authoritative = false) {
        state.status = status;
        hooks.lastStatus = status;
        el.body.dataset.sourceState = status.state || '';
        updateSourceState();
        setText(el.drops, status.dropped === undefined ? '–' : String(status.dropped));
        updateReplay(status.playback, authoritative);
        updateOverlay();
    }

    // --- Images ----------------------------------------------------------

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
    new ResizeObserver(() => {
        if (hooks.lastImage) drawLabels(hooks.lastImage);
    }).observe(el.canvas);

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

    function updateRates() {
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

    // --- Source state and overlay --------------------------------------

    const SOURCE_STATES = {
        streaming: { text: 'streaming', cls: 'streaming' },
        paused: { text: 'paused', cls: 'paused' },
        starting: { text: 'starting', cls: 'notice' },
        reconnecting: { text: 'reconnecting', cls: 'alert' },
        'no-signal': { text: 'no signal', cls: 'alert' },
        ended: { text: 'ended', cls: 'notice' },
        error: { text: 'no signal', cls: 'alert' },
    };

    function updateSourceState() {
        const s = state.status && state.status.state;
        const badge = el.sourceState;
        if (!s || state.connection !== 'live') {
            badge.hidden = true;
            return;
        }
        const look = SOURCE_STATES[s] || { text: s, cls: 'alert' };
        badge.hidden = false;
        badge.className = 'badge ' + look.cls;
        setText(badge, look.text);
        badge.title = state.status.reason || '';
    }

    function updateOverlay() {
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

    function showToast(text) {
        setText(el.toast, text);
        el.toast.hidden = false;
        clearTimeout(state.toastTimer);
        state.toastTimer = setTimeout(() => { el.toast.hidden = true; }, TOAST_MS);
    }

    // --- View: orbit and zoom ------------------------------------------

    // Takes the server's view unless the operator changed it a moment ago
    // (images rendered before our change still carry the old one).
    function adoptView(view, force) {
        if (!force && (state.drag || Date.now() < state.viewLockedUntil)) return;
        for (const key of ['azimuth', 'elevation', 'distance']) {
            if (typeof view[key] === 'number') state.view[key] = view[key];
        }
    }

    function changeView(change, interactive, now = false) {
        Object.assign(state.view, change);
        state.view.azimuth = wrapAzimuth(state.view.azimuth);
        state.view.elevation = clamp(state.view.elevation, ELEVATION_MIN, ELEVATION_MAX);
        state.view.distance = state.view.distance === 0 ? 0 : clamp(state.view.distance, DISTANCE_MIN, DISTANCE_MAX);
        state.viewLockedUntil = Date.now() + LOCAL_WINS_MS;
        state.viewDirty = true;
        state.viewInteractive = interactive;
        const wait = VIEW_INTERVAL_MS - (performance.now() - state.viewSentAt);
        if (now || wait <= 0) {
            flushView();
        } else if (!state.viewTimer) {
            state.viewTimer = setTimeout(flushView, wait);
        }
    }

    function flushView() {
        clearTimeout(state.viewTimer);
        state.viewTimer = 0;
        if (!state.viewDirty) return;
        state.viewDirty = false;
        state.viewSentAt = performance.now();
        state.viewLockedUntil = Date.now() + LOCAL_WINS_MS;
        send({
            type: 'view',
            azimuth: round(state.view.azimuth, 2),
            elevation: round(state.view.elevation, 2),
            distance: round(state.view.distance, 3),
            interactive: state.viewInteractive,
        });
    }

    // The distance zoom starts from: the fitted one the server reports when ours is 0 ("fit").
    function currentDistance() {
        if (state.view.distance > 0) return state.view.distance;
        const img = hooks.lastImage;
        const fitted = img && img.view && img.view.effective_distance;
        return fitted > 0 ? fitted : 6;
    }

    function zoom(steps, interactive) {
        changeView({ distance: currentDistance() * Math.pow(ZOOM_STEP, steps) }, interactive);
    }

    function resetView() {
        changeView({ ...DEFAULT_VIEW }, false, true);
    }

    el.canvas.addEventListener('pointerdown', (e) => {
        if (e.button !== 0) return;
        el.canvas.setPointerCapture(e.pointerId);
        state.drag = {
            id: e.pointerId,
            x: e.clientX,
            y: e.clientY,
            azimuth: state.view.azimuth,
            elevation: state.view.elevation,
            moved: false,
        };
        el.canvas.classList.add('dragging');
    });

    el.canvas.addEventListener('pointermove', (e) => {
        const drag = state.drag;
        if (!drag || e.pointerId !== drag.id) return;
        const dx = e.clientX - drag.x;
        const dy = e.clientY - drag.y;
        if (!drag.moved && Math.abs(dx) + Math.abs(dy) < 2) return;  // a click, not a drag
        drag.moved = true;
        changeView({
            // Dragging right turns the volume's front to the right, as if grabbed.
            azimuth: drag.azimuth + dx * DEG_PER_PX,
            elevation: drag.elevation + dy * DEG_PER_PX,
        }, true);
    });

    function endDrag(e) {
        const drag = state.drag;
        if (!drag || e.pointerId !== drag.id) return;
        state.drag = null;
        el.canvas.classList.remove('dragging');
        // The full-quality render on release never waits for the throttle.
        if (drag.moved) changeView({}, false, true);
    }
    el.canvas.addEventListener('pointerup', endDrag);
    el.canvas.addEventListener('pointercancel', endDrag);

    el.canvas.addEventListener('dblclick', (e) => {
        e.preventDefault();
        resetView();
    });

    el.canvas.addEventListener('wheel', (e) => {
        e.preventDefault();
        // Pixel deltas of about 100 per notch; line deltas of about 3.
        const steps = e.deltaMode === 1 ? e.deltaY / 3 : e.deltaMode === 2 ? e.deltaY * 3 : e.deltaY / 100;
        if (!steps) return;
        zoom(clamp(steps, -5, 5), true);
        clearTimeout(state.wheelTimer);
        state.wheelTimer = setTimeout(() => changeView({}, false, true), WHEEL_SETTLE_MS);
    }, { passive: false });

    el.canvas.addEventListener('keydown', (e) => {
        if (e.altKey || e.ctrlKey || e.metaKey) return;
        const step = e.shiftKey ? 15 : 5;
        const v = state.view;
        switch (e.key) {
            case 'ArrowLeft': changeView({ azimuth: v.azimuth - step }, false); break;
            case 'ArrowRight': changeView({ azimuth: v.azimuth + step }, false); break;
            case 'ArrowUp': changeView({ elevation: v.elevation - step }, false); break;
            case 'ArrowDown': changeView({ elevation: v.elevation + step }, false); break;
            case '+': case '=': zoom(-1, false); break;
            case '-': case '_': zoom(1, false); break;
            case '0': case 'Home': resetView(); break;
            case ' ': togglePlayback(); break;
            case 'f': toggleFullscreen(); break;
            default: return;
        }
        e.preventDefault();
    });

    function toggleFullscreen() {
        if (document.fullscreenElement) {
            document.exitFullscreen().catch(() => {});
        } else {
            document.documentElement.requestFullscreen().catch(() => {});
        }
    }

    // --- Render controls -----------------------------------------------

    // Sets a control from the server's state unless it waits for our own
    // change to come back (or that change got lost for a while).
    function reflect(key, value, apply) {
        const pending = state.pendingRender.get(key);
        if (pending) {
            if (pending.value === value || Date.now() - pending.at > 3000) {
                state.pendingRender.delete(key);
            } else {
                return;
            }
        }
        apply(value);
    }

    function setSelect(select, value) {
        if (typeof value !== 'string') return;
        if (!Array.from(select.options).some((o) => o.value === value)) {
            // A preset or custom function from the config that the menu lacks.
            const option = document.createElement('option');
            option.value = value;
            option.textContent = value;
            select.append(option);
        }
        if (select.value !== value) select.value = value;
    }

    // The legend names the objects function's colours for the fields that use them.
    function updateLegend(field, tf) {
        const legend = document.getElementById('legend');
        const shown = tf === 'objects' && ['object', 'moving', 'stationary'].includes(field);
        legend.hidden = !shown;
        for (const item of legend.querySelectorAll('li')) {
            item.hidden = field !== 'object' && item.dataset.kind !== field;
        }
    }

    function reflectRender(view) {
        if (view.layout) reflect('layout', view.layout, (v) => setSelect(el.layout, v));
        if (view.field) reflect('field', view.field, (v) => setSelect(el.field, v));
        const tf = typeof view.transfer_function === 'string' ? view.transfer_function
            : view.transfer_function && view.transfer_function.preset;
        if (tf) reflect('tf', tf, (v) => setSelect(el.tf, v));
        updateLegend(el.field.value, el.tf.value);
        const g = view.geometry;
        if (view.span) reflect('span', renderMode(view), (v) => setSelect(el.span, v));
        const ill = view.illustration && view.illustration.mode;
        if (ill) reflect('illustration', ill, (v) => setSelect(el.illustration, v));
        if (g) {
            if (typeof g.glyphs === 'boolean') {
                reflect('glyphs', g.glyphs, (v) => { el.glyphs.checked = v; });
            }
            if (typeof g.streamline_steps === 'number') {
                reflect('streamlines', g.streamline_steps > 0, (v) => { el.streamlines.checked = v; });
            }
            if (typeof g.animate === 'boolean') {
                reflect('animate', g.animate, (v) => { el.animate.checked = v; });
            }
        }
    }

    // The Render menu: a span alone, or one of the paper's modes with flow
    // geometry (the server's "mode" sets span, glyphs and streamlines).
    const SPANS = ['none', 'static', 'dynamic'];
    function renderMode(view) {
        const g = view.geometry || {};
        const geometry = g.glyphs && g.streamline_steps > 0;
        if (geometry && view.span === 'dynamic' && g.trace_texture) return 'all';
        if (geometry && view.span === 'static') return 'volume+span+geometry';
        return view.span;
    }

    function sendRender(key, value, message) {
        state.pendingRender.set(key, { value, at: Date.now() });
        send({ type: 'render', ...message });
    }

    el.layout.addEventListener('change', () => {
        sendRender('layout', el.layout.value, { layout: el.layout.value });
    });
    el.field.addEventListener('change', () => {
        // The server picks the field's default colours: take whatever comes back.
        state.pendingRender.delete('tf');
        sendRender('field', el.field.value, { field: el.field.value });
    });
    el.tf.addEventListener('change', () => {
        sendRender('tf', el.tf.value, { transfer_function: { preset: el.tf.value } });
    });
    el.illustration.addEventListener('change', () => {
        const v = el.illustration.value;
        sendRender('illustration', v, { illustration: v });
    });
    el.span.addEventListener('change', () => {
        const v = el.span.value;
        if (SPANS.includes(v)) {
            sendRender('span', v, { span: v });
        } else {
            state.pendingRender.delete('glyphs');
            state.pendingRender.delete('streamlines');
            sendRender('span', v, { mode: v, animate: v === 'all' });
        }
    });
    el.glyphs.addEventListener('change', () => {
        sendRender('glyphs', el.glyphs.checked, { glyphs: el.glyphs.checked });
    });
    el.streamlines.addEventListener('change', () => {
        const on = el.streamlines.checked;
        sendRender('streamlines', on, { streamline_steps: on ? STREAMLINE_STEPS : 0 });
    });
    el.animate.addEventListener('change', () => {
        const on = el.animate.checked;
        // Animation moves the trace lines' stripes: it needs trace lines.
        const lines = on && !el.streamlines.checked ? { streamline_steps: STREAMLINE_STEPS } : {};
        sendRender('animate', on, { animate: on, trace_texture: on, ...lines });
    });
    el.sourceSelect.addEventListener('change', () => switchSource(el.sourceSelect.value));

    // --- Mask tuner ----------------------------------------------------

    // The newest frame with its masks, fetched about twice a second while shown.
    const maskView = $('mask-view');
    const maskToggle = $('masks');
    let maskTimer = 0;
    function refreshMasks() {
        const id = state.source || (state.sources[0] && state.sources[0].id) || '';
        if (!id) return;
        maskView.src = withToken('/api/masks.jpg?source=' + encodeURIComponent(id) + '&t=' + Date.now());
    }
    maskView.addEventListener('load', () => { maskView.hidden = !maskToggle.checked; });
    maskToggle.addEventListener('change', () => {
        clearInterval(maskTimer);
        maskTimer = 0;
        if (!maskToggle.checked) {
            maskView.hidden = true;
            return;
        }
        refreshMasks();
        maskTimer = setInterval(refreshMasks, 500);
    });

    // --- Replay --------------------------------------------------------

    function setPlayButton(paused) {
        el.playIcon.className = 'play-icon ' + (paused ? 'play' : 'pause');
        el.play.setAttribute('aria-label', paused ? 'Resume replay' : 'Pause replay');
        el.play.title = paused ? 'Resume' : 'Pause';
    }

    function updateReplay(playback, authoritative) {
        const seekable = Boolean(playback && playback.seekable);
        el.replay.hidden = !seekable;
        if (!seekable) return;
        // A click's own ack is authoritative; a periodic status may predate the click.
        if (authoritative || Date.now() >= state.playbackLockedUntil) {
            setPlayButton(Boolean(playback.paused));
            const speed = String(playback.speed);
            if (Array.from(el.speed.options).some((o) => o.value === speed) && el.speed.value !== speed) {
                el.speed.value = speed;
            }
        }
        const duration = playback.duration_s;
        const hasDuration = typeof duration === 'number' && duration > 0;
        el.scrub.disabled = !hasDuration;
        if (hasDuration && Number(el.scrub.max) !== duration) el.scrub.max = String(duration);
        setText(el.timeDur, hasDuration ? mmss(duration) : '--:--');

        // A seek replays the frames before the target first: the position
        // runs up to it, so hold the thumb at the target meanwhile.
        const target = state.seekTarget;
        if (target) {
            const arrived = Math.abs(playback.position_s - target.position) < 0.5;
            if (arrived || Date.now() - target.at > 4000) state.seekTarget = null;
        }
        if (!state.scrubbing && !state.seekTarget && typeof playback.position_s === 'number') {
            el.scrub.value = String(playback.position_s);
            setText(el.timePos, mmss(playback.position_s));
            el.scrub.setAttribute('aria-valuetext', mmss(playback.position_s));
        }
    }

    function playbackNow() {
        return state.status && state.status.playback;
    }

    function togglePlayback() {
        const playback = playbackNow();
        if (!playback || !playback.seekable) return;
        const paused = !playback.paused;
        if (send({ type: 'playback', action: paused ? 'pause' : 'resume' })) {
            playback.paused = paused;
            state.playbackLockedUntil = Date.now() + LOCAL_WINS_MS;
            setPlayButton(paused);
        }
    }

    el.play.addEventListener('click', togglePlayback);

    el.speed.addEventListener('change', () => {
        state.playbackLockedUntil = Date.now() + LOCAL_WINS_MS;
        send({ type: 'playback', action: 'speed', speed: Number(el.speed.value) });
    });

    // While the operator holds the thumb, status updates leave it alone.
    el.scrub.addEventListener('pointerdown', () => { state.scrubbing = true; });
    el.scrub.addEventListener('input', () => {
        state.scrubbing = true;
        setText(el.timePos, mmss(Number(el.scrub.value)));
    });
    el.scrub.addEventListener('change', () => {
        const position = Number(el.scrub.value);
        state.scrubbing = false;
        state.seekTarget = { position, at: Date.now() };
        setText(el.timePos, mmss(position));
        send({ type: 'playback', action: 'seek', position_s: round(position, 2) });
    });
    const endScrub = () => { state.scrubbing = false; };
    el.scrub.addEventListener('pointerup', endScrub);
    el.scrub.addEventListener('blur', endScrub);

    // --- Clock -----------------------------------------------------------

    setInterval(() => {
        updateRates();
        if (state.retryTimer) {
            updateConnectionText();
            updateOverlay();
        }
        // A link that went quiet (a half-open TCP connection) never closes by itself.
        if (state.ws && state.connection === 'live' && Date.now() - state.lastMessageAt > STALE_SOCKET_MS) {
            dropSocket();
            scheduleReconnect('reconnecting', 'no data from vvrd');
        }
    }, 250);

    loadSources().then(connect);
})();
