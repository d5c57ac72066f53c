"""Domain ids clear of Fast DDS shared-memory leftovers (et_graph.domains): files only, no DDS."""

import mmap

from et_graph.domains import domain_ports, fresh_domain_id, port_files, remove_stale_ports


def _leave_port(shm, port: int) -> list:
    files = [shm / f"fastrtps_port{port}", shm / f"sem.fastrtps_port{port}_mutex"]
    for path in files:
        path.write_bytes(b"\0" * 4096)
    return files


def test_a_domain_with_leftover_ports_is_not_drawn(tmp_path):
    first = fresh_domain_id(seed=7, shm_dir=tmp_path)
    assert fresh_domain_id(seed=7, shm_dir=tmp_path) == first  # the order comes from the seed
    assert 100 <= first <= 200
    _leave_port(tmp_path, domain_ports(first)[11])
    (tmp_path / "fastrtps_0123456789abcdef").write_bytes(b"")  # a segment, not a port
    assert len(port_files(first, tmp_path)) == 2
    second = fresh_domain_id(seed=7, shm_dir=tmp_path)
    assert second != first
    assert port_files(second, tmp_path) == []


def test_only_unmapped_leftovers_are_removed(tmp_path):
    domain = 150
    stale = _leave_port(tmp_path, domain_ports(domain)[11])
    live = _leave_port(tmp_path, domain_ports(domain)[13])
    other_domain = _leave_port(tmp_path, domain_ports(domain + 1)[11])
    with open(live[0], "r+b") as file, mmap.mmap(file.fileno(), 4096):
        removed = remove_stale_ports(domain, tmp_path)
        assert sorted(removed) == sorted(stale)
    assert not any(path.exists() for path in stale)
    assert all(path.exists() for path in other_domain)
    assert live[0].exists()  # mapped by this process while we cleaned


def test_when_every_domain_has_leftovers_the_stale_ones_are_cleared(tmp_path):
    for domain in range(100, 201):
        _leave_port(tmp_path, domain_ports(domain)[11])
    domain = fresh_domain_id(seed=3, shm_dir=tmp_path)
    assert port_files(domain, tmp_path) == []


def test_a_restarted_process_gets_the_top_participant_id_nobody_maps(tmp_path):
    import xml.etree.ElementTree as ET

    from et_graph.domains import (
        participant_port,
        unused_participant_id,
        write_participant_profile,
    )

    assert participant_port(104, 0) == 33411  # what Fast DDS opened for domain 104 here
    assert unused_participant_id(104, shm_dir=tmp_path) == 31
    assert unused_participant_id(104, taken={31}, shm_dir=tmp_path) == 30
    (busy,) = _leave_port(tmp_path, participant_port(104, 31))[:1]
    with open(busy, "r+b") as file, mmap.mmap(file.fileno(), 4096):
        assert unused_participant_id(104, shm_dir=tmp_path) == 30
    profile = write_participant_profile(tmp_path / "p.xml", 30)
    (participant_id,) = (
        ET.parse(profile)
        .getroot()
        .iter("{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}participantID")
    )
    assert participant_id.text == "30"
