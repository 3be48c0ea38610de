"""Suite-wide guard: no test, and no emulator a test starts, writes the user's own state
(~/.local/state/sitl). A test that forgets --state-dir lands in this session's temporary
folder instead (`sitl.persist.default_state_dir` reads $SITL_STATE_DIR first)."""
import os
import tempfile

# set at import, before any test or subprocess: the emulators inherit the environment
if not os.environ.get("SITL_STATE_DIR"):
    os.environ["SITL_STATE_DIR"] = tempfile.mkdtemp(prefix="sitl-test-state-")
