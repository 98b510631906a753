"""The 3-span scenario the settings-class and scenario-view tests start from: N = 3, a 0.2 s run,
set-points 30 N at v0 = 0.01 m/s (a name per test file, and sections after it)."""
N = 3


def three_span_text(name, extra=""):
    return ('name = "%s"\n[line]\nn = 3\n[simulation]\nduration = 0.2\nevent_time = 0.0\n'
            '[reference]\nv0 = 0.01\ntension = 30\n' % name) + extra
