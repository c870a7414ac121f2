"""Keys never leave the configuration (C4, DESIGN §3; issue 11 item 7, validation part): no verdict and no error
text carries a key or the seal the kernel expected, in any spelling; a key shows only as its SHA-256 fingerprint."""
from __future__ import annotations

import base64
import copy
import hashlib
import hmac

from kernel import Arbiter, CellConfig, Reason
from kernel import wire
from tests.kernel.cells import MS, design7_text

KEY = bytes.fromhex("9f8e7d6c5b4a39281706f5e4d3c2b1a0" * 2)
_CAM1 = design7_text().split('[[sources]]\nid = "cam1"', 1)[1].split("\n\n", 1)[0]   # cam1's entry, as bundled
CELL = CellConfig.from_toml(design7_text().replace(
    '[[sources]]\nid = "cam1"' + _CAM1,
    f'[[sources]]\nid = "cam1"\nrole = "depth"\nintegrity = "hmac"\nkey_hex = "{KEY.hex()}"'))


def spellings(secret: bytes) -> list[str]:
    return [secret.hex(), secret.hex().upper(), repr(secret), base64.b64encode(secret).decode(), secret.hex()[:16],
            secret.hex()[-16:]]


def hostile_claims(now: int):
    good = wire.seal(wire.objects_claim("cam1", 0, 1, now, "0", []), "hmac", KEY)
    yield good                                                     # accepted
    yield good                                                     # repeated
    corrupted = copy.deepcopy(good)
    corrupted["body"]["coverage"] = "1"
    yield corrupted
    yield wire.seal(wire.objects_claim("cam1", 0, 2, now, "0", []), "hmac", bytes(32))
    yield {k: v for k, v in good.items() if k != "hmac"}
    yield dict(good, hmac="zz")
    yield dict(good, hmac=good["hmac"].upper())
    yield dict(good, crc32="00000000")
    yield dict(good, seq="x")
    yield dict(good, body={"coverage": [KEY.hex()], "objects": []})
    yield dict(good, source=KEY.hex())


def test_no_verdict_names_a_key_or_an_expected_seal():
    arb = Arbiter(CELL)
    now = 100 * MS
    seen = []
    for raw in hostile_claims(now):
        unsealed = {k: v for k, v in raw.items() if k not in ("hmac", "crc32")}
        try:
            expected = hmac.new(KEY, wire.canonical_bytes(unsealed), hashlib.sha256).hexdigest()
        except ValueError:
            expected = None
        verdict = arb.submit(raw, now)
        text = repr(verdict) + repr(verdict.to_json())
        for secret in spellings(KEY):
            if secret in repr(raw) and raw.get("source") == KEY.hex():
                continue   # the sender put the key text into the claim itself; only the refusal text is judged
            assert secret not in text, (verdict, secret)
        if expected is not None and expected != raw.get("hmac"):
            assert expected not in text and expected[:16] not in text, verdict
        seen.append(verdict.reason)
    assert Reason.HMAC_MISMATCH in seen and Reason.INTEGRITY_MISSING in seen and seen[0] == Reason.ACCEPTED


def test_an_hmac_mismatch_names_the_key_by_its_fingerprint():
    """The operator can tell which key the kernel used without ever seeing it."""
    forged = wire.seal(wire.objects_claim("cam1", 0, 1, 0, "0", []), "hmac", bytes(32))
    verdict = Arbiter(CELL).submit(forged, 0)
    fingerprint = "sha256:" + hashlib.sha256(KEY).hexdigest()
    assert verdict.reason == Reason.HMAC_MISMATCH and fingerprint[:23] in verdict.detail, verdict
    assert wire.key_fingerprint(KEY) == fingerprint
