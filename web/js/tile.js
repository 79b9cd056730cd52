// One source's tile on the wall: its horseshoe and newest frame, its state,
// rates, last frame time and events; a link to the source's own view.
import { EVENT_TYPES, eventTime } from './events.js';
import { withToken } from './state.js';
import { setText } from './util.js';

// Open events of these types make a tile stand out until they close.
const ALERT_TYPES = { abandoned: 'abandoned object', fell: 'fall' };
const STATE_TEXT = {
    streaming: 'streaming', paused: 'paused', ended: 'ended', connecting: 'connecting',
    reconnecting: 'reconnecting', 'no-signal': 'no signal', error: 'error',
};

function part(tag, className, parent) {
    const node = document.createElement(tag);
    if (className) node.className = className;
    if (parent) parent.append(node);
    return node;
}

export class Tile {
    constructor(source) {
        this.id = source.id;
        const a = this.root = part('a', 'tile');
        a.href = '/?source=' + encodeURIComponent(source.id);
        a.dataset.source = source.id;
        a.dataset.tiles = '0';
        const head = part('header', 'tile-head', a);
        setText(part('span', 'tile-name', head), source.id);
        this.badge = part('span', 'badge', head);
        const body = part('div', 'tile-body', a);
        // Canvases, not blob: images, which the page's CSP does not allow.
        this.horseshoe = part('canvas', 'tile-horseshoe', body);
        this.horseshoe.setAttribute('aria-label', `${source.id}: space-time view`);
        this.frame = part('canvas', 'tile-frame', body);
        this.frame.setAttribute('aria-label', `${source.id}: newest frame`);
        this.horseshoe.hidden = this.frame.hidden = true;
        this.alert = part('p', 'tile-alert', body);
        this.alert.hidden = true;
        this.overlay = part('div', 'overlay tile-overlay', body);
        this.overlayTitle = part('p', 'overlay-title', this.overlay);
        this.overlayDetail = part('p', 'overlay-detail', this.overlay);
        const foot = part('footer', 'tile-foot', a);
        this.rates = part('span', 'tile-rates', foot);
        this.last = part('span', 'tile-last', foot);
        this.events = part('ul', 'tile-events', a);
        this.newest = part('div', 'tile-newest', a);
        this.newest.hidden = true;
        this.thumb = part('img', 'tile-thumb', this.newest);
        this.thumb.alt = '';
        this.newestText = part('span', '', this.newest);
        this.update(source);
    }

    // A tile image: the horseshoe and the newest frame (JPEG blobs), drawn
    // once both are decoded; a newer tile that arrives meanwhile waits.
    show(meta, horseshoe, frame) {
        if (this.drawing) {
            this.queued = [meta, horseshoe, frame];
            return;
        }
        this.drawing = true;
        const decode = (blob) => (blob && blob.size > 0 ? createImageBitmap(blob) : Promise.resolve(null));
        Promise.all([decode(horseshoe), decode(frame)]).then(([a, b]) => {
            this.draw(this.horseshoe, a);
            this.draw(this.frame, b);
            this.root.dataset.tiles = String(Number(this.root.dataset.tiles) + 1);
            this.root.dataset.newestFrame = String(meta.newest_frame);
            this.updateOverlay();
        }).catch(() => {}).finally(() => {
            this.drawing = false;
            const next = this.queued;
            this.queued = null;
            if (next) this.show(...next);
        });
    }

    draw(canvas, bitmap) {
        if (!bitmap) return;
        if (canvas.width !== bitmap.width) canvas.width = bitmap.width;
        if (canvas.height !== bitmap.height) canvas.height = bitmap.height;
        canvas.getContext('2d').drawImage(bitmap, 0, 0);
        bitmap.close();
        canvas.hidden = false;
    }

    // A status message of the source (with its events' summary).
    update(status) {
        this.status = status;
        const st = typeof status.state === 'string' ? status.state : 'connecting';
        this.root.dataset.state = st;
        this.badge.dataset.state = st;
        setText(this.badge, STATE_TEXT[st] || st);
        const fps = Number.isFinite(status.fps_in) ? status.fps_in.toFixed(1) : '–';
        const tile = status.tile && Number.isFinite(status.tile.fps) ? status.tile.fps.toFixed(1) : '–';
        setText(this.rates, `${fps} fps in · ${tile} img/s`);
        setText(this.last, Number.isFinite(status.last_frame_ms)
            ? 'last frame ' + new Date(status.last_frame_ms).toLocaleTimeString() : 'no frame yet');
        this.updateEvents(status.events && typeof status.events === 'object' ? status.events : {});
        this.updateOverlay();
    }

    updateEvents(events) {
        const chips = [];
        let newest = null;
        const alerts = [];
        for (const type of EVENT_TYPES) {
            const e = events[type];
            if (!e || !Number.isFinite(e.count) || e.count <= 0) continue;
            const li = document.createElement('li');
            li.dataset.type = type;
            li.className = 'chip';
            const when = e.newest ? ', newest at ' + eventTime(e.newest) : '';
            li.title = `${type.replace('_', ' ')}: ${e.count}${when}`;
            li.textContent = String(e.count);
            chips.push(li);
            if (e.newest && (!newest || e.newest.start_s > newest.start_s)) newest = e.newest;
            if (ALERT_TYPES[type] && e.open > 0) alerts.push(ALERT_TYPES[type]);
        }
        this.events.replaceChildren(...chips);
        this.root.classList.toggle('alert', alerts.length > 0);
        this.alert.hidden = alerts.length === 0;
        setText(this.alert, alerts.join(', '));
        this.newest.hidden = !newest;
        if (newest) {
            this.newest.dataset.type = newest.type;
            setText(this.newestText, `${newest.type.replace('_', ' ')} ${eventTime(newest)}`);
            const src = typeof newest.thumbnail === 'string' ? withToken(newest.thumbnail) : '';
            this.thumb.hidden = !src;
            if (src && this.thumb.getAttribute('src') !== src) this.thumb.src = src;
        }
    }

    // Why there is no live picture: the source's state, or none.
    updateOverlay() {
        const st = this.root.dataset.state;
        const down = { 'no-signal': 'No signal', reconnecting: 'Reconnecting', error: 'Error',
            connecting: 'Connecting' }[st];
        this.overlay.hidden = !down;
        if (down) {
            setText(this.overlayTitle, down);
            setText(this.overlayDetail, this.status && this.status.reason ? this.status.reason : '');
        }
    }
}
