// The replay bar. For a file or scene: play/pause, speed and the position
// slider. For a recorded camera: the slider spans its recordings by wall
// clock; moving it reviews the past in a ring of its own (other viewers stay
// live), play/pause and speed then act on the review, and Live returns.
// The controls follow the server's status except while the operator holds
// the slider or has just clicked.
import { el } from './dom.js';
import { send } from './protocol.js';
import { LOCAL_WINS_MS, state } from './state.js';
import { mmss, round, setText } from './util.js';

function setPlayButton(paused) {
    el.playIcon.className = 'play-icon ' + (paused ? 'play' : 'pause');
    el.play.setAttribute('aria-label', paused ? 'Resume replay' : 'Pause replay');
    el.play.title = paused ? 'Resume' : 'Pause';
}

// 14:03:27, with the date when not today.
export function clockTime(ms) {
    if (!Number.isFinite(ms)) return '--:--:--';
    const d = new Date(ms);
    const time = d.toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit', hour12: false });
    return d.toDateString() === new Date().toDateString() ? time : d.toLocaleDateString() + ' ' + time;
}

// 'file' (a seekable file or scene), 'review' (a recorded camera's past),
// 'recorded' (a recorded camera, live), or null (no bar).
export function replayMode(status) {
    const playback = status && status.playback;
    if (playback && playback.review) return 'review';
    const recording = status && status.recording;
    if (recording && Number.isFinite(recording.from_ms) && Number.isFinite(recording.to_ms)) {
        return 'recorded';
    }
    if (playback && playback.seekable) return 'file';
    return null;
}

// What the slider shows: seconds into the file, or a wall time in ms.
function position(status, mode) {
    if (mode === 'file') return status.playback.position_s;
    if (mode === 'review') return status.playback.review.time_ms;
    return status.recording.to_ms;
}

function label(mode, value) {
    return mode === 'file' ? mmss(value) : clockTime(value);
}

export function updateReplay(status, authoritative) {
    const mode = replayMode(status);
    el.replay.hidden = !mode;
    el.replay.dataset.mode = mode || '';
    if (!mode) return;
    const playback = status.playback;
    const recorded = mode !== 'file';
    // A live camera cannot pause: play and speed are for files and reviews.
    el.play.hidden = mode === 'recorded';
    el.speedField.hidden = mode === 'recorded';
    el.live.hidden = !recorded;
    el.live.setAttribute('aria-pressed', String(mode === 'recorded'));
    el.live.disabled = mode === 'recorded';
    // A click's own ack is authoritative; a periodic status may predate the click.
    if (mode !== 'recorded' && (authoritative || Date.now() >= state.playbackLockedUntil)) {
        setPlayButton(Boolean(playback.paused));
        const speed = String(playback.speed);
        if (Array.from(el.speed.options).some((o) => o.value === speed) && el.speed.value !== speed) {
            el.speed.value = speed;
        }
    }
    let lo = 0;
    let hi = playback.duration_s;
    if (recorded) {
        lo = status.recording.from_ms;
        hi = status.recording.to_ms;
    }
    const hasRange = typeof hi === 'number' && hi > lo;
    el.scrub.disabled = !hasRange;
    el.scrub.step = recorded ? '100' : '0.04';
    if (hasRange) {
        if (Number(el.scrub.min) !== lo) el.scrub.min = String(lo);
        if (Number(el.scrub.max) !== hi) el.scrub.max = String(hi);
    }
    setText(el.timeDur, hasRange ? label(mode, hi) : '--:--');

    // A seek replays the frames before the target first: the position
    // runs up to it, so hold the thumb at the target meanwhile.
    const now = position(status, mode);
    const target = state.seekTarget;
    if (target) {
        const arrived = typeof now === 'number' && Math.abs(now - target.position) < (recorded ? 1500 : 0.5);
        if (arrived || Date.now() - target.at > 4000) state.seekTarget = null;
    }
    if (!state.scrubbing && !state.seekTarget && typeof now === 'number') {
        el.scrub.value = String(now);
        const text = mode === 'recorded' ? 'Live' : label(mode, now);
        setText(el.timePos, text);
        el.scrub.setAttribute('aria-valuetext', text);
    }
}

function statusNow() {
    return state.status;
}

export function togglePlayback() {
    const status = statusNow();
    const mode = replayMode(status);
    if (mode !== 'file' && mode !== 'review') return;
    const playback = status.playback;
    const paused = !playback.paused;
    if (send({ type: 'playback', action: paused ? 'pause' : 'resume' })) {
        playback.paused = paused;
        state.playbackLockedUntil = Date.now() + LOCAL_WINS_MS;
        setPlayButton(paused);
    }
}

// Reviews a recorded camera from `timeMs` (a wall time) on.
export function review(timeMs) {
    state.seekTarget = { position: timeMs, at: Date.now() };
    return send({ type: 'playback', action: 'review', time_ms: Math.round(timeMs) });
}

export function initReplay() {
    el.play.addEventListener('click', togglePlayback);

    el.speed.addEventListener('change', () => {
        state.playbackLockedUntil = Date.now() + LOCAL_WINS_MS;
        send({ type: 'playback', action: 'speed', speed: Number(el.speed.value) });
    });

    el.live.addEventListener('click', () => {
        state.seekTarget = null;
        send({ type: 'playback', action: 'live' });
    });

    // While the operator holds the thumb, status updates leave it alone.
    el.scrub.addEventListener('pointerdown', () => { state.scrubbing = true; });
    el.scrub.addEventListener('input', () => {
        state.scrubbing = true;
        setText(el.timePos, label(replayMode(statusNow()) || 'file', Number(el.scrub.value)));
    });
    el.scrub.addEventListener('change', () => {
        const value = Number(el.scrub.value);
        const mode = replayMode(statusNow());
        state.scrubbing = false;
        setText(el.timePos, label(mode || 'file', value));
        if (mode === 'recorded' || mode === 'review') {
            review(value);
            return;
        }
        state.seekTarget = { position: value, at: Date.now() };
        send({ type: 'playback', action: 'seek', position_s: round(value, 2) });
    });
    const endScrub = () => { state.scrubbing = false; };
    el.scrub.addEventListener('pointerup', endScrub);
    el.scrub.addEventListener('blur', endScrub);
}
