#!/usr/bin/env python3
"""Load on loopback (issue 15): many clients against one demd while two jobs run.

    bench/load.py --build build [--duration 60] [--submitters 200] [--watchers 100]

Starts `demd serve` (2 workers, tokens for 20 users, a scratch data dir), submits two
bench-4mm jobs that run throughout, then for --duration seconds runs at once:
  * submitters: threads that each submit small jobs in a loop, with a request_id, as one of the
    20 users (quota refusals, RESOURCE_EXHAUSTED, are expected and counted apart);
  * watchers: threads that each hold a WatchJob stream open on a running job, or replay finished
    ones again and again;
  * pollers: threads that time GetJob and ListJobs (the latencies reported), in a process of their
    own so that the submitters' Python threads (one interpreter lock) do not inflate them.
Then checks that every accepted submission is listed, and prints the figures: calls and errors
by code, GetJob/ListJobs p50/p99/max, demd's RSS and thread count before, during and after.
Needs Debian's python3-grpcio and python3-protobuf; the stubs are generated from proto/ with
protoc and /usr/bin/grpc_python_plugin into a temporary directory.
"""
import argparse
import collections
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def generate_stubs(out):
    os.makedirs(out, exist_ok=True)
    subprocess.run(["protoc", "-I", os.path.join(ROOT, "proto"), "--python_out=" + out,
                    "--grpc_python_out=" + out,
                    "--plugin=protoc-gen-grpc_python=/usr/bin/grpc_python_plugin",
                    os.path.join(ROOT, "proto", "dem", "v1", "dem.proto")], check=True)
    for d in ("dem", os.path.join("dem", "v1")):
        open(os.path.join(out, d, "__init__.py"), "a").close()
    sys.path.insert(0, out)


def proc_status(pid):
    fields = {}
    with open("/proc/%d/status" % pid) as f:
        for line in f:
            key, _, value = line.partition(":")
            fields[key] = value.strip()
    return {"rss_mib": int(fields["VmRSS"].split()[0]) / 1024.0,
            "hwm_mib": int(fields["VmHWM"].split()[0]) / 1024.0,
            "threads": int(fields["Threads"])}


def percentile(values, q):
    if not values:
        return float("nan")
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def poll(a):
    """--poll-only: time GetJob and ListJobs until --duration ends; latencies to --json."""
    generate_stubs(os.path.join(a.stubs))
    import grpc  # noqa: E402
    from dem.v1 import dem_pb2, dem_pb2_grpc  # noqa: E402
    stub = dem_pb2_grpc.DemServiceStub(grpc.insecure_channel(a.address))
    md = (("authorization", "Bearer " + a.token),)
    jobs = a.jobs.split(",")
    times = collections.defaultdict(list)
    codes = collections.Counter()
    lock = threading.Lock()
    end = time.time() + a.duration

    def run(i):
        while time.time() < end:
            for kind, call in (("GetJob", lambda: stub.GetJob(
                    dem_pb2.GetJobRequest(id=jobs[i % len(jobs)]), metadata=md, timeout=10)),
                               ("ListJobs", lambda: stub.ListJobs(
                                   dem_pb2.ListJobsRequest(limit=100), metadata=md,
                                   timeout=10))):
                t0 = time.perf_counter()
                try:
                    call()
                    code = "OK"
                except grpc.RpcError as e:
                    code = e.code().name
                with lock:
                    times[kind].append(time.perf_counter() - t0)
                    codes["%s %s" % (kind, code)] += 1
            time.sleep(0.02)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(a.pollers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    with open(a.json, "w") as f:
        json.dump({"latencies": times, "codes": codes}, f)
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--duration", type=float, default=60)
    ap.add_argument("--submitters", type=int, default=200)
    ap.add_argument("--watchers", type=int, default=100)
    ap.add_argument("--pollers", type=int, default=4)
    ap.add_argument("--users", type=int, default=20)
    ap.add_argument("--json", help="also write the figures here")
    ap.add_argument("--poll-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--address", help=argparse.SUPPRESS)
    ap.add_argument("--token", help=argparse.SUPPRESS)
    ap.add_argument("--jobs", help=argparse.SUPPRESS)
    ap.add_argument("--stubs", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.poll_only:
        return poll(a)

    tmp = tempfile.mkdtemp(prefix="dem-load-")
    generate_stubs(os.path.join(tmp, "stubs"))
    import grpc  # noqa: E402
    from dem.v1 import dem_pb2, dem_pb2_grpc  # noqa: E402

    tokens = {"user%02d" % i: "load-token-user%02d-%s" % (i, "x" * 8) for i in range(a.users)}
    admin = "load-token-admin-0123456789"
    with open(os.path.join(tmp, "tokens"), "w") as f:
        for user, tok in tokens.items():
            f.write("%s %s user\n" % (tok, user))
        f.write("%s root admin\n" % admin)
    os.chmod(os.path.join(tmp, "tokens"), 0o600)
    port_file = os.path.join(tmp, "port")
    log = open(os.path.join(tmp, "demd.log"), "w")
    demd = subprocess.Popen([os.path.join(a.build, "server", "demd"), "serve", "--listen",
                             "127.0.0.1:0", "--port-file", port_file, "--data-dir",
                             os.path.join(tmp, "data"), "--workers", "2", "--tokens",
                             os.path.join(tmp, "tokens")], stdout=log, stderr=log)
    for _ in range(300):
        if os.path.exists(port_file):
            break
        time.sleep(0.1)
    address = "127.0.0.1:" + open(port_file).read().strip()
    channel = grpc.insecure_channel(address)
    stub = dem_pb2_grpc.DemServiceStub(channel)
    md = lambda tok: (("authorization", "Bearer " + tok),)  # noqa: E731

    def bench_spec(name):
        s = dem_pb2.JobSpec(fill=0.3, rpm=15, d=0.004, settle_time=0.5, warmup_revolutions=0,
                            sample_revolutions=20, threads=1, name=name,
                            fidelity=dem_pb2.FIDELITY_FAST)
        s.outputs.frame_interval = 0.25
        return s

    # Finished jobs with frames, for watchers that replay them; then two that run throughout.
    tiny = lambda i: dem_pb2.JobSpec(  # noqa: E731
        fill=0.05, rpm=60, d=0.008, settle_time=0.05, warmup_revolutions=0,
        sample_revolutions=0.3, threads=1, seed=1000 + i, name="done-%d" % i)
    done_jobs = [stub.SubmitJob(dem_pb2.SubmitJobRequest(spec=tiny(i)), metadata=md(admin),
                                timeout=10).job.id for i in range(4)]
    for job in done_jobs:
        while stub.GetJob(dem_pb2.GetJobRequest(id=job), metadata=md(admin),
                          timeout=10).state != dem_pb2.JOB_STATE_SUCCEEDED:
            time.sleep(0.2)
    long_jobs = [stub.SubmitJob(dem_pb2.SubmitJobRequest(spec=bench_spec("load-%d" % i)),
                                metadata=md(admin), timeout=10).job.id for i in range(2)]
    time.sleep(2)
    before = proc_status(demd.pid)

    stop = threading.Event()
    lock = threading.Lock()
    codes = collections.Counter()
    accepted = set()
    watch_events = collections.Counter()

    def count(kind, code):
        with lock:
            codes[(kind, code)] += 1

    def submitter(i):
        user = "user%02d" % (i % a.users)
        rng = random.Random(i)
        n = 0
        while not stop.is_set():
            n += 1
            spec = dem_pb2.JobSpec(fill=0.05, rpm=60, d=0.008, settle_time=0.05,
                                   warmup_revolutions=0, sample_revolutions=0.02, threads=1,
                                   seed=rng.randrange(1 << 30), name="s%d-%d" % (i, n))
            req = dem_pb2.SubmitJobRequest(spec=spec, request_id="load-%d-%d" % (i, n))
            try:
                job = stub.SubmitJob(req, metadata=md(tokens[user]), timeout=30).job
                with lock:
                    accepted.add(job.id)
                count("SubmitJob", "OK")
            except grpc.RpcError as e:
                count("SubmitJob", e.code().name)
                if e.code() == grpc.StatusCode.RESOURCE_EXHAUSTED:
                    time.sleep(0.5)

    def watcher(i):
        # Even: follow a running job. Odd: replay finished jobs again and again.
        job = long_jobs[i % 2] if i % 2 == 0 else done_jobs[(i // 2) % len(done_jobs)]
        while not stop.is_set():
            try:
                for ev in stub.WatchJob(dem_pb2.WatchJobRequest(id=job), metadata=md(admin),
                                        timeout=max(1.0, a.duration)):
                    with lock:
                        watch_events[i] += 1
                    if stop.is_set():
                        break
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.DEADLINE_EXCEEDED and not stop.is_set():
                    count("WatchJob", e.code().name)
            if stop.is_set():
                break

    threads = [threading.Thread(target=watcher, args=(i,)) for i in range(a.watchers)]
    threads += [threading.Thread(target=submitter, args=(i,)) for i in range(a.submitters)]
    poll_json = os.path.join(tmp, "poll.json")
    pollers = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--poll-only",
                                "--address", address, "--token", admin, "--jobs",
                                ",".join(long_jobs), "--duration", str(a.duration), "--pollers",
                                str(a.pollers), "--stubs", os.path.join(tmp, "stubs"),
                                "--json", poll_json])
    t_start = time.time()
    for t in threads:
        t.start()
    time.sleep(a.duration / 2)
    during = proc_status(demd.pid)
    time.sleep(a.duration / 2)
    stop.set()
    for t in threads:
        t.join(timeout=a.duration + 30)
    pollers.wait(timeout=a.duration + 60)
    elapsed = time.time() - t_start
    after = proc_status(demd.pid)
    polled = json.load(open(poll_json))
    latencies = polled["latencies"]
    for k, v in polled["codes"].items():
        kind, code = k.split(" ")
        codes[(kind, code)] += v

    # Every accepted job is listed (admin view, page by page).
    listed = set()
    token = ""
    while True:
        page = stub.ListJobs(dem_pb2.ListJobsRequest(limit=1000, page_token=token),
                             metadata=md(admin), timeout=30)
        listed.update(j.id for j in page.jobs)
        token = page.next_page_token
        if not token:
            break
    missing = sorted(accepted - listed)
    demd.send_signal(signal.SIGTERM)
    demd.wait(timeout=60)

    errors = {"%s %s" % k: v for k, v in codes.items()
              if k[1] not in ("OK", "RESOURCE_EXHAUSTED")}
    out = {
        "duration_s": round(elapsed, 1), "submitters": a.submitters, "watchers": a.watchers,
        "pollers": a.pollers, "users": a.users,
        "calls": {"%s %s" % k: v for k, v in sorted(codes.items())},
        "errors_other_than_quota": errors,
        "accepted": len(accepted), "accepted_missing_from_list": len(missing),
        "watch_events": sum(watch_events.values()),
        "latency_ms": {k: {"n": len(v), "p50": 1e3 * percentile(v, 0.5),
                           "p99": 1e3 * percentile(v, 0.99), "max": 1e3 * max(v)}
                       for k, v in latencies.items()},
        "demd_before": before, "demd_during": during, "demd_after": after,
        "demd_exit": demd.returncode,
    }
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    shutil.rmtree(tmp, ignore_errors=True)
    ok = not errors and not missing and out["latency_ms"]["GetJob"]["p99"] < 50
    print("load: %s" % ("targets met" if ok else "TARGETS MISSED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
