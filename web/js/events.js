// Events of the source shown: its history from /api/events, then each
// change as the WebSocket tells it, the newest listed; a click on one (here,
// on a strip or on the image) seeks a replay to just after it.
import { send } from './protocol.js';
import { replayMode, review } from './replay.js';
import { hooks, state, withToken } from './state.js';
import { mmss, round } from './util.js';

export const EVENT_TYPES = ['entered', 'left_scene', 'stopped', 'left_behind', 'abandoned', 'removed',
    'fell', 'scene_empty'];
export const eventsById = new Map();
export let eventsSource = '';

// Whoever draws the events elsewhere (the strips) redraws after each change.
let changed = () => {};
export function onEventsChanged(callback) {
    changed = callback;
}

function validEvent(e) {
    return e && typeof e.id === 'string' && EVENT_TYPES.includes(e.type) &&
        Number.isFinite(e.start_s) && Number.isFinite(e.first_frame);
}

export function onEvent(msg) {
    if (!validEvent(msg.event) || msg.event.source !== state.source) return;
    eventsById.set(msg.event.id, msg.event);
    renderEvents();
}

export function loadEvents(id) {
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

export function eventTime(e) {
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
    changed();
}

export function chooseEvent(e) {
    for (const other of document.querySelectorAll('#event-list li.highlight, .event-marker.highlight')) {
        other.classList.remove('highlight');
    }
    for (const node of document.querySelectorAll('#event-list li, .event-marker')) {
        if (node.dataset.id === e.id) node.classList.add('highlight');
    }
    const status = hooks.lastStatus;
    const mode = replayMode(status);
    const wall = typeof e.wall_start === 'string' ? Date.parse(e.wall_start) : NaN;
    if ((mode === 'recorded' || mode === 'review') && Number.isFinite(wall)) {
        // A recorded camera reviews its past: the window then ends just after the event.
        review(wall + 1000);
    } else if (mode === 'file') {
        send({ type: 'playback', action: 'seek', position_s: round(e.start_s + 1, 2) });
    }
}
