#!/usr/bin/env python3
"""Hostile and careless inputs for mpolc's input checks (issue 31): study files, record
files and flags that a careless or hostile user might give.

Runs the CLI on each case with a 30 s timeout and a 3 GB address-space cap, and classifies
it: clear (exit 0, 1 or 2), panic (101), abort (134 or another signal), hang (timeout).
Also counts exit-0 runs whose output holds inf or NaN. Prints one line per case, then the
counts as JSON.

    python3 scripts/input_battery.py target/release/mpolc [rows.json]
"""
import os, resource, subprocess, sys, json, math, shutil, tempfile, re

CLI = sys.argv[1]
OUT = sys.argv[2] if len(sys.argv) > 2 else None
W = tempfile.mkdtemp(prefix="bat-")
REC = os.path.join(W, "rec.txt")
with open(REC, "w") as f:
    f.write("# dt_s: 0.01\n" + "".join(f"{math.sin(0.3*k)*(1+k%7)/5:.6f}\n" for k in range(300)))

def rec(name, text, mode="w"):
    p = os.path.join(W, name)
    with open(p, mode) as f:
        f.write(text)
    return p

MODEL = """[model]
mass = [[981.0, 0.0, 0.0], [0.0, 981.0, 0.0], [0.0, 0.0, 981.0]]
stiffness = [[2741700.0, -1641600.0, 369100.0], [-1641600.0, 3022200.0, -1624800.0], [369100.0, -1624800.0, 1333600.0]]
damping = [[382.8, -57.3, 61.7], [-57.3, 456.9, -2.6], [61.7, -2.6, 437.5]]
control-location = [[1204140.8944], [0.0], [0.0]]
load-location = [[-981.0], [-981.0], [-981.0]]
"""
CONTROL = """[control]
dt = 0.01
control-weight = [[1488400.0]]
delays = [0, 10]
"""
def study(model=MODEL, control=CONTROL, extra="", record=None):
    record = record if record is not None else f'[[record]]\npath = "{REC}"\n'
    return model + control + extra + record

def sub(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)

cases = []  # (label, argv-after-cli, study text or None)
def add(label, text, cmd="run", args=()):
    cases.append((label, [cmd, "STUDY", *args], text))

# [plant] delay offsets
for v in ["9223372036854775807", "-9223372036854775808", "100000", "1000000000", "1001", "991", "990",
          "-100", "-1", "-10", "-11", "0, 0", "1.5", '"a"', "", "2, -1", "4294967296"]:
    add(f"plant.delay-offset=[{v}]", study(extra=f"[plant]\ndelay-offset = [{v}]\n"))
for v in ["0", "-1", "1e300", "nan", "inf", "[]", "1e-300"]:
    add(f"plant.stiffness-scale={v}", study(extra=f"[plant]\nstiffness-scale = [{v}]\n".replace("[[]]", "[]")))
# control.delays
for v in ["-1", "1001", "1000", "9223372036854775807", "", "0, 0", "1.5", "299", "300", "5000000000"]:
    add(f"control.delays=[{v}]", study(control=sub(CONTROL, "delays = [0, 10]", f"delays = [{v}]")))
add("control.delays=10", study(control=sub(CONTROL, "delays = [0, 10]", "delays = 10")))
# control.dt
for v in ["0", "-1", "1e-300", "1e300", "nan", "inf", '"x"', "1e-9", "5e-324", "3.0"]:
    add(f"control.dt={v}", study(control=sub(CONTROL, "dt = 0.01", f"dt = {v}")))
# model values
for v in ["1e-300", "1e300", "0.0", "-1.0", "nan", "inf", "5e-324"]:
    add(f"model.mass={v}", study(model=MODEL.replace("981.0, 0.0, 0.0], [0.0, 981.0", f"{v}, 0.0, 0.0], [0.0, {v}")))
for v in ["1e300", "1e-300", "0.0", "-1.0"]:
    add(f"model.stiffness={v}", study(model=MODEL.replace("2741700.0", v)))
    add(f"model.damping={v}", study(model=MODEL.replace("382.8", v)))
    add(f"model.control-location={v}", study(model=MODEL.replace("1204140.8944", v)))
    add(f"model.load-location={v}", study(model=MODEL.replace("[[-981.0]", f"[[{v}]")))
add("model.mass non-square", study(model=MODEL.replace("[[981.0, 0.0, 0.0]", "[[981.0, 0.0]")))
add("model.mass empty", study(model=MODEL.replace(MODEL.splitlines()[1], "mass = []")))
# weights
for v in ["0.0", "-1.0", "1e300", "1e-300", "nan", "1.0, 2.0", "5e-324", "1e308"]:
    add(f"control.control-weight={v}", study(control=sub(CONTROL, "[[1488400.0]]", f"[[{v}]]")))
for v in ['"x"', "[[1.0]]", "[]", "1.0"]:
    add(f"control.state-weight={v}", study(control=CONTROL + f"state-weight = {v}\n"))
add("control.algorithms=[]", study(control=CONTROL + "algorithms = []\n"))
add("control.compensation=[]", study(control=CONTROL + "compensation = []\n"))
add("control.predictor=[]", study(control=CONTROL + "predictor = []\n"))
add("control.predictor=x", study(control=CONTROL + 'predictor = "x"\n'))
# record files
fifo = os.path.join(W, "fifo.txt"); os.mkfifo(fifo)
specials = {"/dev/zero": "/dev/zero", "fifo": fifo, "/etc/passwd": "/etc/passwd", "dir": W,
            "missing": os.path.join(W, "nope.txt"), "/dev/null": "/dev/null", "/proc/self/status": "/proc/self/status"}
for label, p in specials.items():
    add(f"record.path={label}", study(record=f'[[record]]\npath = "{p}"\n'))
def rec_case(label, text, scale=None, name="r.txt", mode="w"):
    p = rec(name, text, mode)
    extra = f"scale = {scale}\n" if scale is not None else ""
    add(f"record {label}", study(record=f'[[record]]\npath = "{p}"\n{extra}'))
rec_case("empty", "", name="empty.txt")
rec_case("header only", "# dt_s: 0.01\n", name="h.txt")
rec_case("two dt_s", "# dt_s: 0.01\n# dt_s: 0.02\n" + "0.1\n" * 100, name="two.txt")
rec_case("two npts", "# dt_s: 0.01\n# npts: 100\n# npts: 50\n" + "0.1\n" * 100, name="twon.txt")
rec_case("one sample", "# dt_s: 0.01\n1.0\n", name="one.txt")
rec_case("nonzero at end", "# dt_s: 0.01\n" + "0.0\n" * 299 + "1.0\n", name="end.txt")
rec_case("all zero", "# dt_s: 0.01\n" + "0.0\n" * 300, name="zero.txt")
for v in ["1e308", "-1e308", "1e300", "1e200", "1e154", "nan", "inf", "5e-324", "abc", "1 2", "0x10"]:
    rec_case(f"value {v}", "# dt_s: 0.01\n" + "0.5\n" * 20 + f"{v}\n" + "-0.5\n" * 20, name=f"v_{v.replace(' ', '_')}.txt")
for v in ["0", "-1", "nan", "inf", "1e-300", "1e300", "x", "5e-324"]:
    rec_case(f"dt_s {v}", f"# dt_s: {v}\n" + "0.1\n" * 50, name=f"dt_{v}.txt")
rec_case("npts mismatch", "# dt_s: 0.01\n# npts: 7\n" + "0.1\n" * 50, name="np.txt")
rec_case("no header", "0.1\n" * 50, name="nh.txt")
rec_case("binary", "\x00\x01\xff garbage\n" * 10, name="bin.txt")
rec_case("bad utf8", b"# dt_s: 0.01\n\xff\xfe\n", name="bad8.txt", mode="wb")
rec_case("AT2 bad header", "a\nb\nc\nNOTHING HERE\n0.1 0.2\n", name="x.AT2")
rec_case("AT2 npts huge", "a\nb\nc\nNPTS= 99999999999999999999, DT= 0.01 SEC\n0.1 0.2\n", name="y.AT2")
rec_case("AT2 dt 0", "a\nb\nc\nNPTS= 2, DT= 0.0 SEC\n0.1 0.2\n", name="z.AT2")
rec_case("AT2 1e308", "a\nb\nc\nNPTS= 3, DT= 0.01 SEC\n0.1 1e308 0.2\n", name="w.AT2")
for s in ["1e300", "1e308", "-1e308", "nan", "inf", "0.0", "1e-300", '"x"']:
    add(f"record.scale={s}", study(record=f'[[record]]\npath = "{REC}"\nscale = {s}\n'))
add("record two names", study(record=f'[[record]]\npath = "{REC}"\n[[record]]\npath = "{REC}"\n'))
add("record no path", study(record='[[record]]\nscale = 1.0\n'))
add("record path and glob", study(record=f'[[record]]\npath = "{REC}"\nglob = "*.txt"\n'))
add("record glob none", study(record='[[record]]\nglob = "nothing_*.zzz"\n'))
add("record glob bad dir", study(record='[[record]]\nglob = "nodir/*.txt"\n'))
add("no records", study(record=""))
# excitation (rms command)
KT = "[excitation.kanai-tajimi]\nomega-g = 15.6\nzeta-g = 0.6\nrms = 1.0\n"
for key, vals in {"omega-g": ["1e300", "1e-300", "0.0", "-1.0", "nan", "1e308", "1e10"],
                  "zeta-g": ["0.0", "2.0", "1e-300", "nan"],
                  "rms": ["1e300", "1e-300", "0.0", "-1.0", "1e308", "1e-200", "1e200"]}.items():
    for v in vals:
        old = {"omega-g": "omega-g = 15.6", "zeta-g": "zeta-g = 0.6", "rms": "rms = 1.0"}[key]
        add(f"rms excitation.{key}={v}", study(extra=sub(KT, old, f"{key} = {v}")), cmd="rms")
add("rms s0 and rms", study(extra=KT + "s0 = 1.0\n"), cmd="rms")
add("rms neither", study(extra=KT.replace("rms = 1.0\n", "")), cmd="rms")
for v in ["1e300", "1e-300", "0.0"]:
    add(f"rms clough omega-f={v}", study(extra=KT + f"clough-penzien = {{ omega-f = {v}, zeta-f = 0.6 }}\n"), cmd="rms")
add("rms no excitation", study(), cmd="rms")
# sensors / estimator / actuators
SENS = ('[sensors]\noutputs = ["absolute-acceleration:1", "absolute-acceleration:3", "ground-acceleration"]\n'
        'noise-rms = [0.05, 0.05, 0.05]\n[estimator]\nground-noise-rms = 1.0\n')
for v in ["1e300", "1e-300", "0.0", "-1.0", "nan", "1e-12", "1e308"]:
    add(f"sensors.noise-rms={v}", study(extra=SENS.replace("[0.05, 0.05, 0.05]", f"[{v}, {v}, {v}]")))
    add(f"estimator.ground-noise-rms={v}", study(extra=SENS.replace("ground-noise-rms = 1.0", f"ground-noise-rms = {v}")))
for v in ['"displacement:99"', '"x"', '"displacement:0"', '"displacement:-1"', '"displacement:99999999999999999999"']:
    add(f"sensors.outputs={v}", study(extra=SENS.replace('"ground-acceleration"', v)))
add("sensors.noise-rms short", study(extra=SENS.replace("[0.05, 0.05, 0.05]", "[0.05]")))
for v in ["1e-300", "1e300", "-1.0", "nan", "5e-324", "1e-12"]:
    add(f"actuators.time-constant={v}", study(extra=f"[actuators]\ntime-constant = [{v}]\n"))
for v in ["0.0", "-1.0", "1e300", "nan", "1e-300"]:
    add(f"actuators.force-limit={v}", study(extra=f"[actuators]\nforce-limit = [{v}]\n"))
add("actuators with delay-offset", study(extra="[actuators]\nforce-limit = [1e4]\n[plant]\ndelay-offset = [1]\n"))
# sweep
SW = "[sweep]\ncontrol-weight-factor = { from = 0.1, to = 10.0, count = 3 }\n"
for v in ["[1.0, 2.0, 3]", "[0.1, 10.0, 3.5]", "[]", "1.0", "{ from = 0.0, to = 1.0, count = 3 }",
          "{ from = 0.1, to = 1.0, count = 0 }", "{ from = 1e-300, to = 1e300, count = 3, spacing = \"log\" }",
          "{ from = 0.1, to = 1.0, count = -1 }"]:
    add(f"sweep.control-weight-factor={v}", study(extra=SW.replace("{ from = 0.1, to = 10.0, count = 3 }", v)), cmd="sweep")
for v in ["{ from = 0, to = 1000000000 }", "{ from = 5, to = 1 }", "{ from = 0, to = 10, step = 0 }", "[0, 1]",
          "{ from = -1, to = 3 }", "{ from = 0, to = 299 }"]:
    add(f"sweep.delays={v}", study(extra=SW + f"delays = {v}\n"), cmd="sweep")
# other commands' arguments on a good study
for a in [["--max-delay", "-1"], ["--max-delay", "1000000000"], ["--max-delay", "x"]]:
    add(f"stability {' '.join(a)}", study(control=sub(CONTROL, "delays = [0, 10]", "delays = [0]")), cmd="stability", args=a)
for a in [["--points", "0"], ["--points", "4294967295"], ["--max-hz", "1e300"], ["--max-hz", "nan"], ["--max-hz", "0"]]:
    add(f"frf {' '.join(a)}", study(control=sub(CONTROL, "delays = [0, 10]", "delays = [0]")), cmd="frf", args=a)
add("gains good", study(), cmd="gains")
add("run good", study())
# study paths
for label, p in [("/dev/zero", "/dev/zero"), ("fifo", fifo), ("dir", W), ("/etc/passwd", "/etc/passwd"), ("missing", W + "/no.toml")]:
    cases.append((f"study path {label}", ["run", p], None))
# synth
SYN = ["synth", "--omega-g", "15.6", "--zeta-g", "0.6", "--duration", "2"]
SYN_RMS = SYN + ["--rms", "1.0"]  # a complete command, one argument of which is then changed
for a in [["--target-rms", "1e308"], ["--target-rms", "1e300"], ["--target-rms", "1e-308"], ["--target-rms", "0"],
          ["--target-rms", "-1"], ["--target-rms", "nan"], ["--target-rms", "inf"], ["--s0", "1e308"], ["--s0", "1e300"],
          ["--s0", "-1"], ["--dt", "1e-300"], ["--dt", "0"], ["--dt", "1e300"], ["--seed", "-1"]]:
    cases.append((f"synth {' '.join(a)}", SYN + a, None))
for a in [["--duration", "1e12"], ["--duration", "0"], ["--duration", "-1"], ["--duration", "nan"],
          ["--omega-g", "1e300"], ["--omega-g", "0"], ["--zeta-g", "0"], ["--zeta-g", "1e300"],
          ["--dt", "1e-300"], ["--dt", "0"], ["--dt", "1e300"], ["--rms", "1e308"], ["--rms", "-1"]]:
    argv = list(SYN_RMS)
    if a[0] in argv:
        argv[argv.index(a[0]) + 1] = a[1]
    else:
        argv += a
    cases.append((f"synth {' '.join(a)}", argv, None))

def limit():
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))

counts = {"clear": 0, "panic": 0, "abort": 0, "hang": 0}
suspect = 0
rows = []
for i, (label, argv, text) in enumerate(cases):
    if text is not None:
        p = os.path.join(W, f"s{i}.toml")
        with open(p, "w") as f:
            f.write(text)
        argv = [p if a == "STUDY" else a for a in argv]
    try:
        r = subprocess.run([CLI, *argv], capture_output=True, timeout=30, preexec_fn=limit, stdin=subprocess.DEVNULL)
        rc = r.returncode
        err = r.stderr.decode(errors="replace").strip().splitlines()
        out = r.stdout.decode(errors="replace")
        if rc in (0, 1, 2):
            cls = "clear"
        elif rc == 101:
            cls = "panic"
        else:
            cls = "abort"
        sus = rc == 0 and re.search(r"\b(inf|-inf|NaN|nan)\b", out) is not None
    except subprocess.TimeoutExpired:
        rc, cls, err, sus = "timeout", "hang", [], False
    counts[cls] += 1
    suspect += bool(sus)
    rows.append({"label": label, "rc": rc, "class": cls, "suspect": bool(sus), "stderr": err[-1][:300] if err else ""})
    print(f"{cls:5} {str(rc):7} {'SUSPECT ' if sus else ''}{label}: {err[-1][:200] if err else ''}", flush=True)
print(json.dumps({"inputs": len(cases), **counts, "exit0_with_inf_nan": suspect}))
if OUT:
    json.dump(rows, open(OUT, "w"), indent=1)
shutil.rmtree(W, ignore_errors=True)
