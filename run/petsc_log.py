"""Reading PETSc's -log_view text, for run/bench and run/bench-peer."""
import re


def events(path, stage):
    """name -> (count, max seconds over ranks, total flop) of one stage's events."""
    found, cur = {}, None
    for line in open(path):
        if line.startswith("Object Type") or "Memory usage is given in bytes" in line:
            break
        m = re.match(r"--- Event Stage \d+: (\S+)", line)
        if m:
            cur = m.group(1)
            continue
        f = line.split()
        if cur == stage and len(f) >= 21 and re.match(r"^\d", f[1]):
            t = float(f[3])
            found[f[0]] = (int(f[1]), t, float(f[-1]) * 1e6 * t)
    return found
