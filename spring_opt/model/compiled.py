"""Exact-model Functions compiled to C once and kept in an on-disk cache: an optional speed-up.

CasADi's virtual machines evaluate one exact design point of 256 samples in about 55–180 µs; the
same Function generated as C by CasADi and compiled runs several times faster (docs/map.md). The
expressions are the same (model/period.py); only who runs them changes. The Functions compiled are the
kernel form (model/period.py): a loop over one per-sample kernel, with the problem's values an input,
so one library per (model version, topology, objective, samples) serves every problem.

* ``lookup(fn, identity)``: the compiled twin of ``fn`` if the cache holds it, else ``fn`` itself
  (the library is then *awaited*). Nothing is compiled here, and nothing waits.
* ``start([(fn, identity), ...])``: start compiling those not in the cache yet, in the background,
  and return at once a ``Pending`` (``ready()``, ``compiled``, ``wait()``). The callers run on the
  interpreted Functions meanwhile and call ``refresh()`` at natural points (per map cell, per design,
  per batch): it stats the awaited libraries, and when one has appeared it clears the caches
  registered with ``register_cache``, so that the next ``lookup`` loads it. Map workers are separate
  processes: they find the library their parent compiled the same way. Results are identical either
  way (the same operations, compiled without -ffast-math: bit for bit, tests/test_background_compile.py).
* ``ensure_compiled([(fn, identity), ...])``: ``start(...).wait()``, for who wants to block.

``identity`` is what the caller built ``fn`` from (structural choices only: topology, objective, ...).
The cache key hashes it with the source of the package's model modules, CasADi's version and the
compiler flags, so another problem or another model gets its own entry (hashing the Function's own
serialisation instead costs 0.1 s a Function, a tenth of a cold design). The folder is
``$SPRING_OPT_CACHE`` or ``~/.cache/spring_opt``; ``SPRING_OPT_COMPILE=0`` turns
the whole mechanism off (everything interpreted). Without a C compiler, or when a compile fails,
everything stays interpreted, silently.

The cache can never take the program down (issue 24): a library is loaded only when its size and
checksum (``<key>.sum``, written when it was compiled) match and a child process has loaded it once on
this machine (``<key>.ok``, written by the compile itself); a bad one is renamed to ``.bad`` with one
warning. A cache folder that cannot be written means interpreted, with one warning. A compile never
holds up exit: the compiler is killed after ``COMPILE_TIMEOUT_S``, at exit (its build folder removed),
and with the process that started it (a supervisor kills its process group, ``_SUPERVISOR``); the
build folder of a process that was killed (its id is in the folder's name) is removed by the next
start. A key that another live process is compiling is not compiled twice; a compile that failed is
not retried in the same process.
"""

from __future__ import annotations

import atexit
import functools
import hashlib
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import casadi as ca

#: For this machine's processor, on x86-64 (where gcc and clang both take the flag): the vector steps
#: in its widest vectors (AVX2 here). A 256-sample objective of ten designs ran 1.15-1.3× faster, of
#: 29 designs 1.3-1.4× (2026-12-21, docs/map.md). The cache key holds the processor (``_processor``).
NATIVE = ("-march=native",) if platform.machine().lower() in ("x86_64", "amd64") else ()
#: Compiler flags. The kernel-form Functions (model/period.py) are 30-55 KB of C: -O3 compiles one in
#: 0.4-0.8 s of CPU and runs it 1.5-2× faster than -O1 (its vector steps are vectorised); measured
#: 2026-12-20, docs/map.md. (The unrolled form's 0.6-1.2 MB of C took 4 s at -O1 on a quiet core.)
#: -ffp-contract=off: no fused multiply-adds, which NATIVE would allow, so that the compiled values
#: stay bit for bit the interpreted ones.
FLAGS = ("-O3", *NATIVE, "-ffp-contract=off", "-fPIC", "-shared")


def enabled() -> bool:
    return os.environ.get("SPRING_OPT_COMPILE", "1") != "0" and _compiler() is not None


@functools.lru_cache(maxsize=1)
def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")


def cache_dir() -> Path:
    return Path(os.environ.get("SPRING_OPT_CACHE") or Path.home() / ".cache" / "spring_opt")


#: The package's files the compiled expressions are built from, by path below ``spring_opt/``: every
#: module of model/ and the optimiser's modules that add expressions (the objective and limit rows).
#: tests/test_compiled_cache.py fails when a module these import is missing here.
MODEL_SOURCES = ("model/*.py", "optimise/case.py", "optimise/nlp.py", "optimise/objectives.py")


def model_source_files() -> list[Path]:
    """The files of MODEL_SOURCES, sorted (the hash's order)."""
    package = Path(__file__).resolve().parent.parent
    return sorted({f for pattern in MODEL_SOURCES for f in package.glob(pattern)})


@functools.lru_cache(maxsize=1)
def _processor() -> str:
    """What NATIVE compiles for: the processor's model and feature flags (Linux), else what the
    platform says; a cache folder shared by machines of other processors then holds a library each."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            first = f.read(1 << 16).split("\n\n", 1)[0]
        return "\n".join(line for line in first.splitlines() if line.startswith(("vendor_id", "model name", "flags")))
    except OSError:
        return f"{platform.machine()} {platform.processor()}"


@functools.lru_cache(maxsize=1)
def _source_hash() -> str:
    package = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256(ca.__version__.encode() + " ".join(FLAGS).encode()
                            + (_processor().encode() if NATIVE else b""))
    for path in model_source_files():
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _key(identity: str) -> str:
    return "so_" + hashlib.sha256((_source_hash() + identity).encode()).hexdigest()[:24]


def _library(identity: str) -> Path:
    return cache_dir() / f"{_key(identity)}.so"


#: A compile that takes longer than this [s] is killed and its Function stays interpreted (a
#: 256-sample objective takes 4 s on a quiet core, 20-45 s on a loaded one).
COMPILE_TIMEOUT_S = 300.0
#: A build folder (``BUILD_PREFIX``) older than this [s] belongs to no running compile: one killed with
#: its process leaves it behind, and the next compile removes it.
STALE_BUILD_S = 2 * COMPILE_TIMEOUT_S
BUILD_PREFIX = "build_"
#: How long the child process that test-loads a library the first time may take [s].
TEST_LOAD_TIMEOUT_S = 60.0

_warned: set = set()


def _warn(text: str) -> None:
    """One warning line per distinct text and process (stderr; never stdout)."""
    if text not in _warned:
        _warned.add(text)
        warnings.warn(text, CacheWarning, stacklevel=3)


class CacheWarning(UserWarning):
    """The compile cache could not be used: the run goes on interpreted, with the same results."""


def _checksum(path: Path) -> str:
    """Size and SHA-256 of a file, as written beside each library (``.sum``)."""
    data = path.read_bytes()
    return f"{len(data)} {hashlib.sha256(data).hexdigest()}"


def _quarantine(path: Path, why: str) -> None:
    """Rename a bad library away (``.bad``), with one warning; the run goes on interpreted."""
    try:
        os.replace(path, path.with_name(path.name + ".bad"))
    except OSError:
        pass
    _warn(f"compile cache: {path} {why}; renamed to {path.name}.bad, running interpreted")


def _trusted(path: Path, key: str) -> bool:
    """Whether the library at ``path`` may be loaded into this process: its size and checksum are the
    ones written when it was compiled, and a child process has loaded it once on this machine (a
    truncated or foreign library can crash the process that loads it, e.g. with a bus error)."""
    stamp, tested = path.with_suffix(".sum"), path.with_suffix(".ok")
    try:
        checksum = stamp.read_text(encoding="ascii").strip()
        if checksum != _checksum(path):
            _quarantine(path, "does not match its checksum")
            return False
    except FileNotFoundError:
        _quarantine(path, "has no checksum")
        return False
    except (OSError, UnicodeDecodeError):
        return False
    try:
        if tested.read_text(encoding="ascii").strip() == checksum:  # this very library loaded before
            return True
    except (OSError, UnicodeDecodeError):
        pass
    ok = _loads_in_child(path, key)
    if not ok:
        _quarantine(path, "cannot be loaded")
        return False
    try:
        tested.write_text(checksum, encoding="ascii")
    except OSError:
        pass
    return True


def cached(identity: str) -> bool:
    """Whether the cache holds a library for ``identity`` (not yet checked: ``lookup`` checks it), so
    that a caller builds the Function to look up only where one may be found; a library not there
    is awaited, as by ``lookup``."""
    if not enabled():
        return False
    try:
        path = _library(identity)
        if path.is_file():
            return True
        _awaited[_key(identity)] = path  # as lookup does: refresh() says when it appears
        return False
    except OSError:
        return False


def _loads_in_child(path: Path, key: str) -> bool:
    """Whether a child process loads the library at ``path`` and finds its Function's entry points
    (a crash there cannot take this one down). By ctypes, without CasADi, whose import took the child
    0.15-0.2 s of CPU a library (2026-12-21); CasADi's own loader reads the same symbols."""
    code = ("import ctypes, sys\n"
            f"lib = ctypes.CDLL({str(path)!r})\n"
            f"n_in, n_out = getattr(lib, {key + '_n_in'!r}), getattr(lib, {key + '_n_out'!r})\n"
            "n_in.restype = n_out.restype = ctypes.c_longlong\n"
            f"getattr(lib, {key!r}), getattr(lib, {key + '_work'!r})\n"
            "sys.exit(0 if n_in() >= 0 and n_out() >= 0 else 1)\n")
    try:
        return subprocess.run([sys.executable, "-S", "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              timeout=TEST_LOAD_TIMEOUT_S).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def lookup(fn: ca.Function, identity: str) -> ca.Function:
    """``fn`` compiled, if its library is in the cache and trusted (``_trusted``); else ``fn``, and the
    library is awaited: ``refresh`` says when it appears."""
    if not enabled():
        return fn
    try:
        key, path = _key(identity), _library(identity)
        if not path.is_file() or not _trusted(path, key):
            _awaited[key] = path
            return fn
        _awaited.pop(key, None)
        return ca.external(key, str(path))
    except (OSError, RuntimeError):  # an unreadable cache or a library CasADi refuses: interpret instead
        return fn


def runs_compiled(fn: ca.Function) -> bool:
    """Whether ``fn`` runs a library: ``lookup``'s External itself, or a Function that calls one (the
    kernel form's problem-bound wrapper, model/period.py ``bind_problem``; a batch's map). Not a
    Function (vectorised.BatchedPeriod, the interpreted objective): no."""
    if not isinstance(fn, ca.Function):
        return False
    if fn.is_a("External"):
        return True
    if fn.is_a("Map"):
        return any(runs_compiled(f) for f in fn.find_functions())
    if not fn.is_a("MXFunction"):
        return False
    return any(fn.instruction_id(k) == ca.OP_CALL and runs_compiled(fn.instruction_MX(k).which_function())
               for k in range(fn.n_instructions()))


#: key -> library path of the Functions ``lookup`` returned interpreted in this process.
_awaited: dict[str, Path] = {}
#: What ``refresh`` clears when an awaited library appears: the caches that hold looked-up Functions.
_caches: list = []


def register_cache(clear) -> None:
    """Have ``refresh`` call ``clear()`` (e.g. an lru_cache's ``cache_clear``) when an awaited library
    appears, so that the next lookups through that cache load it."""
    if clear not in _caches:
        _caches.append(clear)


def refresh() -> bool:
    """Whether a library that ``lookup`` found missing in this process has appeared since (compiled in
    the background here, or by another process, e.g. a map's parent for its workers); the registered
    caches are then cleared, so that the next lookups load it. One ``stat`` per awaited library: call
    it at natural points (per cell, per design, per batch)."""
    appeared = [key for key, path in list(_awaited.items()) if path.is_file()]
    if not appeared:
        return False
    for key in appeared:
        _awaited.pop(key, None)
    for clear in _caches:
        clear()
    return True


def interpreted() -> int:
    """How many Functions this process runs interpreted while their library is awaited in the cache
    folder (0: all that were looked up run compiled, or none was looked up)."""
    folder = cache_dir()
    return sum(path.parent == folder for path in list(_awaited.values()))


def _usable_cache() -> Path | None:
    """The cache folder, made if needed and writable; None (with one warning) where it cannot be."""
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        _warn(f"compile cache: {folder} is not a writable folder ({exc.strerror or exc}); running interpreted")
        return None
    return folder


def _build_owner(build: Path) -> int | None:
    """The process id in a build folder's name (``build_<pid>_<key>_...``), None in another name."""
    parts = build.name[len(BUILD_PREFIX):].split("_")
    return int(parts[0]) if parts and parts[0].isdigit() else None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process: alive
        return True
    return True


def _live_build(build: Path, now: float) -> bool:
    """Whether a build folder belongs to a compile still running: its process is alive (a process that
    was killed left it behind) and it is younger than STALE_BUILD_S."""
    try:
        young = now - build.stat().st_mtime <= STALE_BUILD_S
    except OSError:
        return False
    owner = _build_owner(build)
    return young and (owner is None or (owner != os.getpid() or build in _own_builds) and _alive(owner))


def _remove_stale_builds(folder: Path) -> None:
    """Build folders no running compile owns: left by a process killed during its compile."""
    now = time.time()
    for build in folder.glob(f"{BUILD_PREFIX}*"):
        try:
            if build.is_dir() and not _live_build(build, now):
                shutil.rmtree(build, ignore_errors=True)
        except OSError:
            pass


def _compiling_elsewhere(folder: Path, key: str) -> bool:
    """Whether another live process is compiling ``key`` now (its build folder is there)."""
    now = time.time()
    return any(_build_owner(b) not in (None, os.getpid()) and _live_build(b, now)
               for b in folder.glob(f"{BUILD_PREFIX}*_{key}_*"))


#: CasADi's code generator options: no header, no comments (they print every constant matrix again).
CODEGEN_OPTIONS = {"with_header": False, "verbose": False}


#: A compile runs in this small supervisor, in a process group of its own: it runs the compiler on
#: the C code ``start`` wrote, and kills the whole group (the driver cc and its cc1, as, ld) once the
#: process that started it is gone, even SIGKILLed (PR_SET_PDEATHSIG on the driver alone left cc1
#: running for half a minute); that process stops the group by its id on a timeout or at exit. It
#: imports no CasADi: the C code of a kernel-form Function takes 3-7 ms to generate in the caller,
#: where the supervisor's own import of CasADi took 0.15-0.2 s of CPU a compile (2026-12-21).
_SUPERVISOR = """
import os, signal, subprocess, sys, time
parent, command = int(sys.argv[1]), sys.argv[2:]
child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
while child.poll() is None:
    if os.getppid() != parent:
        os.killpg(0, signal.SIGKILL)
    time.sleep(0.2)
sys.exit(child.returncode)
"""


def _kill_group(process: subprocess.Popen) -> None:
    """Stop a supervised compile: its supervisor, the compiler and the compiler's own children."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except OSError:
        pass
    process.wait()


class _Job:
    """One Function compiled in the background: its key, build folder, compiler and outcome."""

    def __init__(self, key: str, build: Path, source: Path, target: Path):
        self.key, self.build, self.source, self.target = key, build, source, target
        self.process: subprocess.Popen | None = None
        self.done = threading.Event()
        self.ok = False
        self.stopped = False  # by ``stop``: neither installed nor warned about


_jobs: dict[tuple, _Job] = {}  # (cache folder, key) -> this process's compile of it (running or finished)
_own_builds: set = set()      # this process's build folders still in use
_lock = threading.Lock()
_swept: set = set()           # the cache folders whose stale build folders this process removed


class Pending:
    """Compiles running in the background (``start``): ``ready()`` once they all ended, ``compiled``
    how many gave a library, ``wait()`` to block. The Functions themselves are what ``lookup`` gives
    (after ``refresh`` at a natural point): interpreted until their library is there, then compiled."""

    def __init__(self, jobs: list[_Job]):
        self.jobs, self.started = jobs, time.monotonic()

    @property
    def count(self) -> int:
        """Functions being compiled."""
        return len(self.jobs)

    @property
    def compiled(self) -> int:
        """Libraries these compiles have put in the cache so far."""
        return sum(job.ok for job in self.jobs)

    def ready(self) -> bool:
        return all(job.done.is_set() for job in self.jobs)

    def wait(self, timeout: float | None = None) -> int:
        """Block until every compile ended (or ``timeout`` [s]); returns ``compiled``."""
        deadline = None if timeout is None else time.monotonic() + timeout
        for job in self.jobs:
            job.done.wait(None if deadline is None else max(0.0, deadline - time.monotonic()))
        return self.compiled


def start(functions) -> Pending:
    """Start compiling, in the background, the (Function, identity) pairs whose library is neither in
    the cache nor being compiled (by this process or another live one); returns at once. The C code
    is generated here (CasADi objects stay in the calling thread; 3-7 ms a kernel-form Function), the
    compiler run by a supervisor (``_SUPERVISOR``); the compilers run in parallel, each
    killed after COMPILE_TIMEOUT_S and with this process, and a finished library is checked (a child
    loads it) before it is put in the cache. A failing compile, or a cache folder that cannot be
    written, leaves the Functions interpreted."""
    if not enabled():
        return Pending([])
    todo = [(fn, _key(identity)) for fn, identity in functions if not _library(identity).is_file()]
    if not todo:  # nothing to compile: the sweep alone, silently (the folder may be read-only)
        if str(cache_dir()) not in _swept and cache_dir().is_dir():
            _swept.add(str(cache_dir()))
            _remove_stale_builds(cache_dir())
        return Pending([])
    folder = _usable_cache()
    if folder is None:
        return Pending([])
    if str(folder) not in _swept:
        _swept.add(str(folder))
        _remove_stale_builds(folder)
    jobs, new = [], []
    for fn, key in dict((key, (fn, key)) for fn, key in todo).values():
        with _lock:
            job = _jobs.get((str(folder), key))
        if job is not None and not job.done.is_set():
            jobs.append(job)  # running here already
            continue
        if job is not None or _compiling_elsewhere(folder, key):
            continue  # failed here once (not retried in this process), or another process compiles it
        try:
            job = _generate(fn, key, folder)
        except (OSError, RuntimeError) as exc:
            _warn(f"compile cache: cannot write the C code in {folder} ({exc}); running interpreted")
            continue
        jobs.append(job)
        new.append(job)
    if new:
        compiler = _compiler()
        threading.Thread(target=_compile, args=(new, compiler, folder), name="spring_opt-compile",
                         daemon=True).start()
    return Pending(jobs)


def _generate(fn: ca.Function, key: str, folder: Path) -> _Job:
    """``fn``'s C code in a new build folder of this process, for the supervisor to compile."""
    build = Path(tempfile.mkdtemp(dir=folder, prefix=f"{BUILD_PREFIX}{os.getpid()}_{key}_"))
    with _lock:
        _own_builds.add(build)
    job = _Job(key, build, build / f"{key}.c", build / f"{key}.so")
    with _lock:
        _jobs[(str(folder), key)] = job
    try:
        _write_source(fn, key, build)  # CasADi objects stay in this thread; the supervisor runs the compiler
    except BaseException:
        _finish(job)
        raise
    return job


def _compile(jobs: list[_Job], compiler: str, folder: Path) -> None:
    """The compile thread: every compiler at once (each under ``_SUPERVISOR``), each awaited until the
    common deadline, then checked and installed."""
    try:
        for job in jobs:
            if job.stopped:
                _finish(job)
                continue
            try:
                job.process = subprocess.Popen(
                    [sys.executable, "-S", "-c", _SUPERVISOR, str(os.getpid()),
                     compiler, *FLAGS, str(job.source), "-o", str(job.target), "-lm"],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
            except OSError:
                _finish(job)
                continue
            if job.stopped:  # stop() ran while this one started
                _kill_group(job.process)
        deadline = time.monotonic() + COMPILE_TIMEOUT_S
        for job in jobs:
            if job.process is None:
                continue
            try:
                status = job.process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _kill_group(job.process)
                if not job.stopped:
                    _warn(f"compile cache: the compiler took over {COMPILE_TIMEOUT_S:g} s and was stopped; "
                          f"running interpreted")
                _finish(job)
                continue
            if status == 0 and job.target.is_file() and not job.stopped:
                _install(job, folder)
            _finish(job)
    finally:
        for job in jobs:
            _finish(job)


def _install(job: _Job, folder: Path) -> None:
    """A compiled library into the cache: its checksum and, once a child has loaded it, its ``.ok``
    first, then the library itself (atomic: a reader sees all or nothing, and finds both beside it)."""
    library = folder / f"{job.key}.so"
    try:
        checksum = _checksum(job.target)
        if not _loads_in_child(job.target, job.key):
            _warn(f"compile cache: the library compiled for {library.name} cannot be loaded; running interpreted")
            return
        library.with_suffix(".sum").write_text(checksum, encoding="ascii")
        library.with_suffix(".ok").write_text(checksum, encoding="ascii")
        os.replace(job.target, library)
        job.ok = True
    except OSError as exc:
        if folder.is_dir():  # not when the cache folder itself went away meanwhile (a temporary one)
            _warn(f"compile cache: cannot write {library} ({exc.strerror}); running interpreted")


def _finish(job: _Job) -> None:
    """A compile ended, however: its build folder removed, waiters woken."""
    if job.done.is_set():
        return
    shutil.rmtree(job.build, ignore_errors=True)
    with _lock:
        _own_builds.discard(job.build)
    job.done.set()


@atexit.register
def stop() -> None:
    """Stop the compiles this process runs, and remove their build folders (at exit: exit never waits
    for a compiler). Their Functions stay interpreted."""
    with _lock:
        running = [job for job in _jobs.values() if not job.done.is_set()]
    for job in running:
        job.stopped = True
        if job.process is not None and job.process.poll() is None:
            _kill_group(job.process)
        job.done.wait(5.0)  # the compile thread removes the build folder
        shutil.rmtree(job.build, ignore_errors=True)


def _named(fn: ca.Function, key: str) -> ca.Function:
    """``fn`` under the library's symbol name ``key``: an SX Function inlined into one, an MX Function
    (the kernel form: a map over one per-sample kernel, model/period.py) called from one, so that its
    map stays a loop in the C instead of being unrolled."""
    inputs = fn.mx_in() if fn.is_a("MXFunction") else fn.sx_in()
    return ca.Function(key, inputs, fn.call(inputs))


def _write_source(fn: ca.Function, key: str, folder: Path) -> Path:
    """``folder/<key>.c``: the C code of ``fn`` under the library's symbol name ``key``."""
    generator = ca.CodeGenerator(f"{key}.c", CODEGEN_OPTIONS)
    generator.add(_named(fn, key))
    generator.generate(str(folder) + os.sep)
    return folder / f"{key}.c"


def generated_source(fn: ca.Function, key: str = "so_source") -> str:
    """The C that ``ensure_compiled`` compiles for ``fn`` (deterministic: its size is tested)."""
    with tempfile.TemporaryDirectory() as tmp:
        return _write_source(fn, key, Path(tmp)).read_text(encoding="ascii")


def ensure_compiled(functions) -> int:
    """Compile the (Function, identity) pairs whose library is not in the cache yet, all compilers at
    once, and wait for them (``start(...).wait()``); returns how many were compiled. A failing
    compile, or a cache folder that cannot be written, leaves the Functions interpreted."""
    return start(functions).wait()
