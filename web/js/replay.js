// Replay of a file or scene: play/pause, speed and the position slider,
// which follow the server's playback status except while the operator
// holds the slider or has just clicked.
import { el } from './dom.js';
import { send } from './protocol.js';
import { LOCAL_WINS_MS, state } from './state.js';
import { mmss, round, setText } from './util.js';

function setPlayButton(paused) {
    el.playIcon.className = 'play-icon ' + (paused ? 'play' : 'pause');
    el.play.setAttribute('aria-label', paused ? 'Resume replay' : 'Pause replay');
    el.play.title = paused ? 'Resume' : 'Pause';
}

export function updateReplay(playback, authoritative) {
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

export function togglePlayback() {
    const playback = playbackNow();
    if (!playback || !playback.seekable) return;
    const paused = !playback.paused;
    if (send({ type: 'playback', action: paused ? 'pause' : 'resume' })) {
        playback.paused = paused;
        state.playbackLockedUntil = Date.now() + LOCAL_WINS_MS;
        setPlayButton(paused);
    }
}

export function initReplay() {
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
}
