// The event strips: the window shown, and for a file its whole duration with
// the window shown as a band; both by media time (a stream started by a seek
// numbers its frames afresh, its times go on).
import { chooseEvent, eventsById, eventTime } from './events.js';
import { hooks } from './state.js';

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

// After each image and each change of the events.
export function drawTimeline() {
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
