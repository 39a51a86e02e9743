"""POST /processes/tsunami2d/execution, behind the route: parse, idempotency, admission,
reuse of an identical result, insertion into the queue."""

from __future__ import annotations

import hashlib
import json
import math
import re
import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np

from .deps import Services
from .jobs.store import IdempotencyConflict, Job, QueueFull
from .outputs import complete_outputs, link_results, remove_results
from .problems import (
    IDEMPOTENCY_CONFLICT,
    INVALID_REQUEST,
    INVALID_SCENE,
    Problem,
    too_many_jobs,
    where,
)
from .scenes import admit
from .sweep import SWEEP_PROCESS_ID, submit_sweep
from .views import PROCESS_ID

MAX_KEY_LENGTH = 255
#: Deepest nesting of arrays and objects accepted in a request body. A scene needs 9 levels
#: (inputs.scene.bodies[0].fill.polygon[0][0] inside the body object, one more for a
#: qualified value); anything far deeper is an attack on the parser, or on whatever
#: recurses over the stored request later.
MAX_JSON_DEPTH = 32


@dataclass(frozen=True)
class Submitted:
    job: Job
    created: bool  # False: an earlier job was returned (same Idempotency-Key and body)


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


# A JSON string (or an unterminated one running to the end, so that no later quote is tried
# again: the scan stays linear) and every byte that is not a bracket.
# No possessive quantifiers (Python >= 3.11 only): the two alternatives start on different
# bytes, so the scan cannot backtrack.
_STRING = re.compile(rb'"(?:[^"\\]|\\.)*(?:"|\\?\Z)', re.DOTALL)
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b"[]{}")


def json_depth(body: bytes) -> int:
    """Deepest nesting of arrays and objects in the JSON text ``body``, found without parsing
    it (the json module recurses once per level and fails with a RecursionError near 1000)."""
    brackets = _STRING.sub(b"", body).translate(None, _NOT_BRACKETS)
    if not brackets:
        return 0
    codes = np.frombuffer(brackets, dtype=np.uint8)
    opens = (codes == ord("[")) | (codes == ord("{"))
    return int(np.cumsum(np.where(opens, 1, -1)).max())


def _first_non_finite(data: Any) -> list[str | int]:
    """The location of the first non-finite float in parsed JSON (depth-first)."""
    stack: list[tuple[list[str | int], Any]] = [([], data)]
    while stack:
        loc, node = stack.pop()
        if isinstance(node, float) and not math.isfinite(node):
            return loc
        if isinstance(node, dict):
            stack.extend(([*loc, k], v) for k, v in reversed(node.items()))
        elif isinstance(node, list):
            stack.extend(([*loc, i], node[i]) for i in reversed(range(len(node))))
    return []


def _too_deep(depth: int | None) -> Problem:
    found = f"is nested {depth} levels deep" if depth else "is nested too deeply"
    return Problem(
        400,
        "Bad request",
        f"the body {found}; at most {MAX_JSON_DEPTH} levels of arrays and objects are "
        "accepted (a scene needs about 10)",
        type=INVALID_REQUEST,
        limit={"name": "max_json_depth", "maximum": MAX_JSON_DEPTH},
    )


def parse_body(body: bytes) -> dict[str, Any]:
    """The execute request as a dict: 400 if it is not a JSON object or is nested deeper than
    :data:`MAX_JSON_DEPTH`; 422 naming the field of a number beyond double precision (1e400,
    which Python's json would turn into inf)."""
    depth = json_depth(body)
    if depth > MAX_JSON_DEPTH:
        raise _too_deep(depth)
    overflowed: list[str] = []

    def parse_float(text: str) -> float:
        value = float(text)
        if not math.isfinite(value):
            overflowed.append(text)
        return value

    try:
        data = json.loads(body, parse_constant=_reject_constant, parse_float=parse_float)
    except RecursionError:  # the scan above missed it (e.g. a UTF-16 body): same answer
        raise _too_deep(None) from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise Problem(
            400, "Bad request", f"the body is not valid JSON: {exc}", type=INVALID_REQUEST
        ) from None
    if overflowed:
        loc = _first_non_finite(data)
        text = overflowed[0] if len(overflowed[0]) <= 40 else overflowed[0][:37] + "..."
        msg = f"{text} is beyond the range of a double (about 1.8e308); give a finite number"
        scene = loc[:2] == ["inputs", "scene"]
        raise Problem(
            422,
            "Invalid scene" if scene else "Invalid request",
            f"{where(loc)}: {msg}",
            type=INVALID_SCENE if scene else INVALID_REQUEST,
            errors=[{"loc": loc, "msg": msg, "type": "finite_number"}],
        )
    if not isinstance(data, dict):
        raise Problem(
            400,
            "Bad request",
            'the body must be a JSON object {"inputs": {"scene": {...}}}',
            type=INVALID_REQUEST,
        )
    return data


def scene_of(data: dict[str, Any]) -> Any:
    """The scene input of an execute request (inline value; references are refused)."""
    inputs = data.get("inputs")

    def bad(msg: str, loc: list[str]) -> Problem:
        return Problem(
            422,
            "Invalid request",
            msg,
            type=INVALID_REQUEST,
            errors=[{"loc": loc, "msg": msg, "type": "value_error"}],
        )

    if not isinstance(inputs, dict):
        raise bad('the request needs "inputs": {"scene": {...}}', ["inputs"])
    unknown = sorted(set(inputs) - {"scene"})
    if unknown:
        raise bad(
            f"unknown inputs {unknown}; the process takes one input, 'scene'",
            ["inputs", unknown[0]],
        )
    if "scene" not in inputs:
        raise bad("the input 'scene' is missing", ["inputs", "scene"])
    scene = inputs["scene"]
    if isinstance(scene, dict) and "href" in scene and "materials" not in scene:
        raise bad(
            "scenes given by reference (href) are not supported; send the scene inline",
            ["inputs", "scene", "href"],
        )
    if (
        isinstance(scene, dict)
        and set(scene) <= {"value", "mediaType", "encoding", "schema"}
        and "value" in scene
    ):
        scene = scene["value"]  # a qualified input value
    return scene


def request_hash(data: dict[str, Any]) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _check_key(key: str) -> None:
    if not 1 <= len(key) <= MAX_KEY_LENGTH or not key.isprintable():
        raise Problem(
            400,
            "Bad request",
            f"Idempotency-Key must be 1 to {MAX_KEY_LENGTH} printable characters",
            type=INVALID_REQUEST,
        )


def _replay(existing: Job, rhash: str) -> Submitted:
    if existing.request_hash != rhash:
        raise Problem(
            409,
            "Idempotency-Key already used",
            "this Idempotency-Key was used with a different request body "
            f"(job {existing.id}); use a new key for a new request",
            type=IDEMPOTENCY_CONFLICT,
            jobID=existing.id,
        )
    return Submitted(existing, created=False)


def submit(
    services: Services,
    owner: str,
    body: bytes,
    idempotency_key: str | None,
    process_id: str = PROCESS_ID,
    client: str | None = None,
) -> Submitted:
    """Create (or find, for a repeated Idempotency-Key) the job of one execute request of
    ``process_id`` (``tsunami2d``, or ``tsunami2d-sweep``: see :mod:`.sweep`). ``client``:
    the caller's address, when the queue quota counts per address (auth off)."""
    settings, store = services.settings, services.store
    data = parse_body(body)
    rhash = request_hash(data)
    if idempotency_key is not None:
        _check_key(idempotency_key)
        existing = store.by_idempotency_key(owner, idempotency_key)
        if existing is not None:
            return _replay(existing, rhash)
    if process_id == SWEEP_PROCESS_ID:
        try:
            sweep = submit_sweep(services, owner, data, rhash, idempotency_key, client)
            return Submitted(sweep, True)
        except IdempotencyConflict as exc:
            return _replay(exc.existing, rhash)
    admitted = admit(scene_of(data), settings)
    job_id = str(uuid.uuid4())
    common: dict[str, Any] = {
        "job_id": job_id,
        "owner": owner,
        "process_id": PROCESS_ID,
        "scene": admitted.canonical,
        "scene_hash": admitted.scene_hash,
        "engine_version": admitted.engine_version,
        "idempotency_key": idempotency_key,
        "request_hash": rhash,
        "estimate": admitted.estimate,
        "client": client,
    }
    try:
        job = _reuse(services, admitted.scene_hash, common) if settings.reuse_results else None
        if job is None:
            job = store.insert(**common, max_unfinished=settings.max_queued_jobs_per_client)
    except IdempotencyConflict as exc:  # a concurrent request with the same key won the race
        return _replay(exc.existing, rhash)
    except QueueFull as exc:
        raise too_many_jobs(exc.count, settings.max_queued_jobs_per_client, client) from None
    services.scheduler.wake()
    return Submitted(job, created=True)


def _reuse(services: Services, scene_hash: str, common: dict[str, Any]) -> Job | None:
    """A new successful job sharing the files of an identical finished one of the same owner,
    or None. Only the owner's own: reusing another key's result would tell this key (by
    ``reusedResult``, and by the instant answer) that someone else ran the same scene."""
    store, scheduler = services.store, services.scheduler
    previous = store.reusable(scene_hash, common["owner"])
    if previous is None:
        return None
    source = scheduler.job_dir(previous.id)
    outputs = complete_outputs(source)
    if outputs is None:
        return None
    target = scheduler.job_dir(common["job_id"])
    try:
        with scheduler.leases.holding(previous.id):  # retention leaves the source meanwhile
            link_results(source, target)
    except (OSError, Problem):  # Problem: the source is being deleted right now
        remove_results(target)
        return None
    try:
        return store.insert(
            **common,
            status="successful",
            progress=100.0,
            message=(
                "successful: result reused from an identical scene run earlier (same "
                f"canonical scene JSON and engine {common['engine_version']}); not recomputed"
            ),
            reused_from=previous.id,
            outputs=outputs,
        )
    except BaseException:
        remove_results(target)
        raise
