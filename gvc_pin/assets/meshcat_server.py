"""The meshcat server of gvc-sim --view (meshcat.servers.zmqserver), run by gvc_pin.view as
``python -c``: it serves the folder given as its first argument, web and ZMQ bound to the address
given as its second (127.0.0.1 unless the user asks)."""

import sys

import meshcat.servers.zmqserver as z
import tornado.websocket

z.VIEWER_ROOT = sys.argv.pop(1)  # our page (legend and title) beside meshcat's viewer


def forward_to_websockets(self, frames):  # a tab closing meanwhile must not leave the client unanswered
    for websocket in list(self.websocket_pool):
        try:
            websocket.write_message(frames[2], binary=True)
        except tornado.websocket.WebSocketClosedError:
            pass


z.ZMQWebSocketBridge.forward_to_websockets = forward_to_websockets
make_app = z.ZMQWebSocketBridge.make_app


def bound_app(self):  # meshcat binds its web server to every interface: bind it to our host alone
    app = make_app(self)
    listen = app.listen
    app.listen = lambda port, **kwargs: listen(port, address=self.host, **kwargs)
    return app


z.ZMQWebSocketBridge.make_app = bound_app
bridge = z.ZMQWebSocketBridge(host=sys.argv.pop(1))  # its ZMQ socket too (tcp://HOST:PORT)
print(f"zmq_url={bridge.zmq_url}", flush=True)
print(f"web_url={bridge.web_url}", flush=True)
bridge.run()
