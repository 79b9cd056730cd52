#!/usr/bin/python3
"""A real RTSP server for the tests: GStreamer's gst-rtsp-server on loopback.

    rtsp_server.py PORT FRAMES [--fps 25] [--user NAME --password WORD] [--udp]

Serves rtsp://127.0.0.1:PORT/scene: the PNG images FRAMES/0000.png, 0001.png, ...
in a loop at FPS, encoded as H.264 (x264, zero latency, a keyframe a second)
and paced by the server's clock like a camera. Each client gets its own
stream from the first image. FRAMES "pattern:NAME" serves GStreamer's moving
test picture NAME (ball, smpte, ...) at 320x240 instead, "file:CLIP.mp4" an
H.264 MP4 clip as it is (to the clip's end). With --user and --password, only that user may
play (RTSP basic authentication). Prints "ready" once it listens; runs until
SIGTERM or SIGINT.

Run with Debian's /usr/bin/python3 (python3-gi, gir1.2-gst-rtsp-server-1.0,
gstreamer1.0-plugins-{base,good,ugly}).
"""

import argparse
import os
import signal
import sys

import gi

gi.require_version("Gst", "1.0")
gi.require_version("GstRtspServer", "1.0")
from gi.repository import GLib, Gst, GstRtspServer  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("port", type=int)
    parser.add_argument("frames")
    parser.add_argument("--fps", type=int, default=25)
    parser.add_argument("--user")
    parser.add_argument("--password")
    args = parser.parse_args()

    Gst.init(None)
    if args.frames.startswith("file:"):
        source = ""
    elif args.frames.startswith("pattern:"):
        # GStreamer's own moving test picture (ball, smpte, ...) at 320x240.
        source = (
            f"videotestsrc is-live=true pattern={args.frames[len('pattern:'):]} ! "
            f"video/x-raw,width=320,height=240,framerate={args.fps}/1 ! videoconvert ! "
        )
    else:
        count = len([f for f in os.listdir(args.frames) if f.endswith(".png")])
        if count == 0:
            sys.exit(f"rtsp_server: no PNG images in {args.frames}")
        location = os.path.join(args.frames, "%04d.png")
        source = (
            f'multifilesrc location="{location}" index=0 stop-index={count - 1} loop=true '
            f"caps=image/png,framerate={args.fps}/1 ! pngdec ! videoconvert ! "
        )
    launch = (
        f"( {source}video/x-raw,format=I420 ! "
        f"x264enc tune=zerolatency speed-preset=ultrafast key-int-max={args.fps} ! "
        "rtph264pay name=pay0 pt=96 config-interval=1 )"
    )
    if args.frames.startswith("file:"):
        # A recorded clip's H.264 as it is (MP4), paced by its own timestamps.
        launch = (
            f'( filesrc location="{args.frames[len("file:"):]}" ! qtdemux ! '
            "h264parse config-interval=-1 ! rtph264pay name=pay0 pt=96 )"
        )
    factory = GstRtspServer.RTSPMediaFactory()
    factory.set_launch(launch)
    factory.set_shared(False)

    server = GstRtspServer.RTSPServer()
    server.set_address("127.0.0.1")
    server.set_service(str(args.port))
    if args.user is not None:
        auth = GstRtspServer.RTSPAuth()
        token = GstRtspServer.RTSPToken()
        token.set_string("media.factory.role", "viewer")
        auth.add_basic(GstRtspServer.RTSPAuth.make_basic(args.user, args.password or ""), token)
        server.set_auth(auth)
        permissions = GstRtspServer.RTSPPermissions()
        permissions.add_permission_for_role("viewer", "media.factory.access", True)
        permissions.add_permission_for_role("viewer", "media.factory.construct", True)
        factory.set_permissions(permissions)
    server.get_mount_points().add_factory("/scene", factory)
    if server.attach(None) == 0:
        sys.exit(f"rtsp_server: cannot listen on 127.0.0.1:{args.port}")

    loop = GLib.MainLoop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        GLib.unix_signal_add(GLib.PRIORITY_DEFAULT, sig, loop.quit)
    print("ready", flush=True)
    loop.run()


if __name__ == "__main__":
    main()
