#!/usr/bin/python3
"""Loopback RTSP server for cuetrack's capture tests (GStreamer RTSP server).

Serves a video file (default: OpenCV's vtest.avi) as Motion-JPEG over RTP at
rtsp://127.0.0.1:PORT/MOUNT, decoding and re-encoding with GStreamer
(avidemux + avdec_* from gstreamer1.0-libav, jpegenc + rtpjpegpay from
gstreamer1.0-plugins-good). The file loops, so a client can read for as long
as it likes; every client gets its own pipeline from the start of the file.

    rtsp_server.py --port 8554 [--mount /vtest] [--file vtest.avi]
    rtsp_server.py --check        # exit 0 if everything needed is installed

Prints "READY rtsp://127.0.0.1:PORT/MOUNT" on stdout once listening; exits
on SIGTERM/SIGINT. Exit code 2 means a GStreamer component is missing
(tests skip), 1 any other failure.
"""
import argparse
import os
import signal
import sys

VTEST = "/usr/share/doc/opencv-doc/examples/data/vtest.avi"
NEEDED = ["filesrc", "decodebin", "videoconvert", "jpegenc", "rtpjpegpay", "videorate"]


def load_gst():
    try:
        import gi
        gi.require_version("Gst", "1.0")
        gi.require_version("GstRtspServer", "1.0")
        from gi.repository import GLib, Gst, GstRtspServer
    except (ImportError, ValueError) as e:
        print("missing: GStreamer RTSP server bindings (gir1.2-gst-rtsp-server-1.0, python3-gi): %s" % e,
              file=sys.stderr)
        sys.exit(2)
    Gst.init(None)
    missing = [n for n in NEEDED if Gst.ElementFactory.find(n) is None]
    if missing:
        print("missing GStreamer elements: %s" % ", ".join(missing), file=sys.stderr)
        sys.exit(2)
    return GLib, Gst, GstRtspServer


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, default=8554)
    ap.add_argument("--mount", default="/vtest")
    ap.add_argument("--file", default=VTEST)
    ap.add_argument("--fps", type=int, default=10, help="output rate")
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args()

    GLib, Gst, GstRtspServer = load_gst()
    if not os.path.isfile(a.file):
        print("missing video file: %s" % a.file, file=sys.stderr)
        sys.exit(2)
    # The file must decode here (avdec_msmpeg4v3 for vtest.avi).
    probe = Gst.parse_launch("filesrc location=\"%s\" ! decodebin ! fakesink" % a.file)
    probe.set_state(Gst.State.PAUSED)
    ok, _, _ = probe.get_state(5 * Gst.SECOND)
    probe.set_state(Gst.State.NULL)
    if ok != Gst.StateChangeReturn.SUCCESS:
        print("cannot decode %s with GStreamer (gstreamer1.0-libav installed?)" % a.file, file=sys.stderr)
        sys.exit(2)
    if a.check:
        print("ok")
        return 0

    class LoopingFactory(GstRtspServer.RTSPMediaFactory):
        def do_create_element(self, url):
            return Gst.parse_launch(
                "( filesrc location=\"%s\" ! decodebin ! videoconvert ! videorate ! video/x-raw,framerate=%d/1 "
                "! jpegenc quality=85 ! rtpjpegpay name=pay0 pt=26 )" % (a.file, a.fps))

        def do_configure(self, media):
            # Loop: seek back to the start at the end of the file.
            def on_msg(bus, msg, element):
                if msg.type == Gst.MessageType.EOS:
                    element.seek_simple(Gst.Format.TIME, Gst.SeekFlags.FLUSH, 0)
                return True
            element = media.get_element()
            bus = element.get_bus() if hasattr(element, "get_bus") else None
            if bus is not None:
                bus.add_watch(GLib.PRIORITY_DEFAULT, on_msg, element)

    server = GstRtspServer.RTSPServer()
    server.set_address("127.0.0.1")
    server.set_service(str(a.port))
    factory = LoopingFactory()
    factory.set_shared(False)
    server.get_mount_points().add_factory(a.mount, factory)
    if server.attach(None) == 0:
        print("cannot listen on 127.0.0.1:%d" % a.port, file=sys.stderr)
        return 1
    loop = GLib.MainLoop()
    for s in (signal.SIGTERM, signal.SIGINT):
        GLib.unix_signal_add(GLib.PRIORITY_HIGH, s, loop.quit)
    print("READY rtsp://127.0.0.1:%d%s" % (a.port, a.mount), flush=True)
    loop.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
