// vvr viewer: shows the live space-time volume that vvrd renders and streams
// over the vvr.v1 WebSocket, and sends the operator's view, render and replay
// changes back. Native ES modules (js/), no build step; the server's CSP
// allows only same-origin scripts, styles and WebSockets.
//
// The entry: with several sources and none named in the address, the wall
// of every source (wall.js); else the single-source view (viewer.js), which
// takes the protocol's messages, then connects.
import { connect, fetchSources, loadSources } from './js/protocol.js';
import { state } from './js/state.js';
import { startViewer } from './js/viewer.js';
import { startWall } from './js/wall.js';

const sources = state.source ? null : await fetchSources();
if (sources && sources.length > 1) {
    startWall(sources);
} else {
    startViewer();
    loadSources().then(connect);
}
