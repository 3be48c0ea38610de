"""Scripted mission tests (`sitl test`) and fault campaigns (`sitl campaign`).

Both drive a real emulator process over MAVLink (pymavlink), as a user's own script would.
"""
