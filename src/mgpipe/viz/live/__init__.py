"""Live steering in the browser (``mgpipe serve``, docs/serve.md): a page that plays the motion
the server streams and sends the keys and clicks that steer it. Imports ``synth.live``.

- ``page``: the page (``live.html``, ``live.css``, ``live.js``: package data) and its config
- ``server``: ``LiveServer``, the session ticked every 0.1 s behind JSON over HTTP, loopback only
"""
