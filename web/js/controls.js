// The render controls (layout, field, colours, render mode, surface, flow
// geometry) and the legend: each change goes to the server, and the menus
// follow the server's state as images and hellos report it.
import { el } from './dom.js';
import { send } from './protocol.js';
import { state } from './state.js';

const STREAMLINE_STEPS = 30;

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

export function reflectRender(view) {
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

export function initControls() {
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
}
