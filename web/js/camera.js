// Orbit and zoom of the single-source view: drag, wheel and keys on the
// canvas change the view, sent to the server at most 20 times a second.
import { el } from './dom.js';
import { send } from './protocol.js';
import { togglePlayback } from './replay.js';
import { DEFAULT_VIEW, LOCAL_WINS_MS, hooks, state } from './state.js';
import { clamp, round, wrapAzimuth } from './util.js';

const DEG_PER_PX = 0.4;
const ELEVATION_MIN = -85;
const ELEVATION_MAX = 89;
const DISTANCE_MIN = 0.25;
const DISTANCE_MAX = 10000;
const ZOOM_STEP = 1.1;
const VIEW_INTERVAL_MS = 50;      // at most 20 view messages a second
const WHEEL_SETTLE_MS = 250;      // wheel pause that counts as "released"

// Takes the server's view unless the operator changed it a moment ago
// (images rendered before our change still carry the old one).
export function adoptView(view, force) {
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

function toggleFullscreen() {
    if (document.fullscreenElement) {
        document.exitFullscreen().catch(() => {});
    } else {
        document.documentElement.requestFullscreen().catch(() => {});
    }
}

export function initCamera() {
    // A drag orbits wherever it starts on the image, on an event marker too:
    // the stage takes the pointer, and only a pointer that moves is captured,
    // so that a click on a marker still chooses its event.
    el.stage.addEventListener('pointerdown', (e) => {
        if (e.button !== 0) return;
        if (e.target !== el.canvas && !e.target.closest('.event-marker')) return;
        state.drag = {
            id: e.pointerId,
            x: e.clientX,
            y: e.clientY,
            azimuth: state.view.azimuth,
            elevation: state.view.elevation,
            moved: false,
        };
    });

    el.stage.addEventListener('pointermove', (e) => {
        const drag = state.drag;
        if (!drag || e.pointerId !== drag.id) return;
        const dx = e.clientX - drag.x;
        const dy = e.clientY - drag.y;
        if (!drag.moved && Math.abs(dx) + Math.abs(dy) < 2) return;  // a click, not a drag
        if (!drag.moved) {
            el.canvas.setPointerCapture(e.pointerId);
            el.canvas.classList.add('dragging');
        }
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
    // Anywhere: a press that left the stage before it moved ends here too.
    window.addEventListener('pointerup', endDrag);
    window.addEventListener('pointercancel', endDrag);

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
}
