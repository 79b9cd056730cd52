// Small pure helpers shared by the viewer's modules.

export const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));
// Azimuth into [-180, 180) so it never leaves the server's [-360, 360].
export const wrapAzimuth = (a) => ((((a + 180) % 360) + 360) % 360) - 180;
export const round = (x, digits) => Number(x.toFixed(digits));

export function mmss(seconds) {
    if (!Number.isFinite(seconds) || seconds < 0) return '--:--';
    const s = Math.floor(seconds);
    const m = Math.floor(s / 60);
    return String(m).padStart(2, '0') + ':' + String(s % 60).padStart(2, '0');
}

export function formatMs(ms) {
    if (ms === null || !Number.isFinite(ms)) return '–';
    if (ms >= 10000) return (ms / 1000).toFixed(1) + ' s';
    return Math.max(0, Math.round(ms)) + ' ms';
}

// Writes only on change, so unchanged text neither reflows nor re-announces.
export function setText(node, text) {
    if (node.textContent !== text) node.textContent = text;
}
