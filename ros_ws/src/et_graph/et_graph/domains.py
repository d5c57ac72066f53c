"""ROS domain ids for a run on this machine, clear of Fast DDS shared-memory leftovers.

Under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` Jazzy's rmw_fastrtps always adds Fast DDS's
shared-memory transport, which keeps one ``/dev/shm/fastrtps_port<N>`` file (and its
``sem.fastrtps_port<N>_mutex``) per participant port ``N``. The port numbers are the RTPS
well-known ports of the domain (RTPS 2.2, 9.6.1.1: ``7400 + 250 * domain + ...``). A process that
dies by SIGKILL -- our crash and fault tests, a robot's power cut -- leaves its ports behind, and
a later participant of the same domain that is given the same participant id reopens that port
(the survivors still have it mapped), which is the suspected way a restarted node stays deaf to
its peers (eProsima/Fast-DDS#2811). CI saw a server restarted twice in a row never hear the
simulator, with every earlier graph of its pytest process in the same domain; this machine has
not reproduced it. So every graph takes a domain without such files and tidies the unused ones
of its domain when it stops, and a process restarted after a crash joins as a participant id
nobody holds (a Fast DDS XML profile), never on its dead predecessor's port.
"""

from __future__ import annotations

import os
import random
import re
from pathlib import Path

SHM_DIR = Path("/dev/shm")
"""Where Fast DDS keeps its shared-memory files on Linux."""
PORT_BASE = 7400
"""RTPS port base (PB)."""
DOMAIN_GAIN = 250
"""RTPS domain id gain (DG): the ports of domain d are [PB + DG d, PB + DG (d + 1))."""
USER_UNICAST_OFFSET, PARTICIPANT_GAIN = 11, 2
"""RTPS d3 and PG: participant p of domain d receives user data on PB + DG d + d3 + PG p."""
LOCALHOST_PARTICIPANTS = 32
"""Participant ids 0-31: under LOCALHOST rmw_fastrtps discovers peers by probing this many ids'
ports on 127.0.0.1 (``maxInitialPeersRange``), so a participant must take one of them."""
DOMAIN_RANGE = (100, 200)
"""The domain ids a run draws from (inclusive): clear of 0 (the ROS default) and of the
robot deployments' own ids, below 232, the highest valid one for these ports."""

_PORT_FILE = re.compile(r"(?:sem\.)?fastrtps_port(?P<port>\d+)(?:_mutex|_el|_sl)?")


def domain_ports(domain_id: int) -> range:
    """The UDP / shared-memory port numbers of domain ``domain_id``."""
    start = PORT_BASE + DOMAIN_GAIN * domain_id
    return range(start, start + DOMAIN_GAIN)


def port_files(domain_id: int, shm_dir: Path = SHM_DIR) -> list[Path]:
    """Fast DDS shared-memory port files (segments, mutexes, locks) of domain ``domain_id``."""
    ports = domain_ports(domain_id)
    try:
        names = os.listdir(shm_dir)
    except OSError:  # no /dev/shm (not Linux): nothing to avoid
        return []
    return sorted(
        shm_dir / name
        for name in names
        if (match := _PORT_FILE.fullmatch(name)) and int(match["port"]) in ports
    )


def mapped_files(under: Path = SHM_DIR, proc_dir: Path = Path("/proc")) -> set[str]:
    """Paths under ``under`` that a live process (one whose maps this user may read) has
    mapped: a Fast DDS port in use is mapped by its listener and by every writer to it."""
    prefix = str(under).rstrip("/") + "/"
    mapped: set[str] = set()
    for maps in proc_dir.glob("[0-9]*/maps"):
        try:
            text = maps.read_text()
        except OSError:  # gone meanwhile, or another user's
            continue
        for line in text.splitlines():
            fields = line.split(maxsplit=5)  # address perms offset dev inode [path]
            path = fields[5] if len(fields) == 6 else ""
            if path.startswith(prefix):
                mapped.add(path.removesuffix(" (deleted)"))
    return mapped


def remove_stale_ports(domain_id: int, shm_dir: Path = SHM_DIR) -> list[Path]:
    """Remove this user's port files of domain ``domain_id`` whose port no live process maps
    (any of its files: segment, mutex, lock), the leftovers of dead participants; returns what
    was removed. Ports in use, and other users' files, are kept."""
    mapped = mapped_files(shm_dir)
    uid = os.getuid()
    files = port_files(domain_id, shm_dir)
    in_use = {_port(path) for path in files if str(path) in mapped}
    removed = []
    for path in files:
        try:
            if _port(path) in in_use or path.stat().st_uid != uid:
                continue
            path.unlink()
        except OSError:
            continue
        removed.append(path)
    return removed


def _port(path: Path) -> int:
    return int(_PORT_FILE.fullmatch(path.name)["port"])


def fresh_domain_id(seed: int, shm_dir: Path = SHM_DIR) -> int:
    """A domain id in ``DOMAIN_RANGE`` with no Fast DDS port files on this machine, tried in
    an order drawn from ``seed``; if every one has some, the first whose leftovers could all
    be removed, else the first of the order."""
    order = list(range(DOMAIN_RANGE[0], DOMAIN_RANGE[1] + 1))
    random.Random(seed).shuffle(order)
    for domain_id in order:
        if not port_files(domain_id, shm_dir):
            return domain_id
    for domain_id in order:
        remove_stale_ports(domain_id, shm_dir)
        if not port_files(domain_id, shm_dir):
            return domain_id
    return order[0]


def participant_port(domain_id: int, participant_id: int) -> int:
    """The user-data unicast port of participant ``participant_id`` of domain ``domain_id``."""
    return (
        PORT_BASE
        + DOMAIN_GAIN * domain_id
        + USER_UNICAST_OFFSET
        + PARTICIPANT_GAIN * participant_id
    )


def unused_participant_id(
    domain_id: int, taken: set[int] = frozenset(), shm_dir: Path = SHM_DIR
) -> int:
    """The highest participant id below ``LOCALHOST_PARTICIPANTS`` that is not in ``taken``
    and whose port no live process maps (participants start from 0 upwards, so the top ids
    are free); a RuntimeError if there is none."""
    mapped = mapped_files(shm_dir)
    for participant_id in reversed(range(LOCALHOST_PARTICIPANTS)):
        port = shm_dir / f"fastrtps_port{participant_port(domain_id, participant_id)}"
        if participant_id not in taken and str(port) not in mapped:
            return participant_id
    raise RuntimeError(f"no free DDS participant id in domain {domain_id}")


def write_participant_profile(path: Path, participant_id: int) -> Path:
    """A Fast DDS XML profile (for ``FASTRTPS_DEFAULT_PROFILES_FILE``) whose default
    participant takes id ``participant_id``; rmw_fastrtps keeps it and still applies the
    discovery range (its transports, initial peers) on top."""
    path.write_text(
        '<?xml version="1.0" encoding="UTF-8" ?>\n'
        '<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">\n'
        '  <participant profile_name="et_restarted" is_default_profile="true">\n'
        f"    <rtps><participantID>{participant_id}</participantID></rtps>\n"
        "  </participant>\n"
        "</profiles>\n"
    )
    return path
