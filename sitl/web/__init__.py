"""The fault console (`sitl run --web`): a page served by the emulator process itself.

`console` turns `VehicleView` read-outs into JSON frames and console requests into the
MAVLink layer's own entry points (a lambda slider is a PARAM_SET of SIM_MOTn_LAMBDA, a
glitch an INJECT_FAILURE through the commands TABLE); `server` is the aiohttp side
(token, static files, the WebSocket, wall-clock sampling). The page is `static/`: plain
HTML, CSS and JavaScript, nothing fetched from elsewhere. aiohttp is the ``web`` extra.
"""
