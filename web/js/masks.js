// The mask tuner: the newest frame with its masks, fetched about twice a
// second while the Masks box is ticked.
import { $ } from './dom.js';
import { sourceId, withToken } from './state.js';

export function initMasks() {
    const maskView = $('mask-view');
    const maskToggle = $('masks');
    let maskTimer = 0;
    function refreshMasks() {
        const id = sourceId();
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
}
