// vvr viewer: shows the live space-time volume that vvrd renders and streams
// over the vvr.v1 WebSocket, and sends the operator's view, render and replay
// changes back. Native ES modules (js/), no build step; the server's CSP
// allows only same-origin scripts, styles and WebSockets.
//
// The entry: starts the view the page shows, which takes the protocol's
// messages, then connects.
import { connect, loadSources } from './js/protocol.js';
import { startViewer } from './js/viewer.js';

startViewer();
loadSources().then(connect);
