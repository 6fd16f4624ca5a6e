"""Fake Spot pieces: TLS material, depth rendering, lease rules."""

from __future__ import annotations

import numpy as np
import pytest
from cryptography import x509

from hal.fake import open_fake_backend
from sim_backend.fake_spot.certs import generate_tls
from sim_backend.fake_spot.core import FakeSpotCore
from sim_backend.fake_spot.images import DEPTH_SOURCES, ground_plane_caster, render_depth


def test_server_cert_covers_spot_robot_names_and_is_signed_by_the_ca() -> None:
    tls = generate_tls()
    cert = x509.load_pem_x509_certificate(tls.cert_pem)
    ca = x509.load_pem_x509_certificate(tls.ca_pem)
    names = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "*.spot.robot" in names.get_values_for_type(x509.DNSName)
    cert.verify_directly_issued_by(ca)
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca


def test_depth_of_flat_ground_matches_geometry() -> None:
    odom_T_body = np.eye(4)
    odom_T_body[2, 3] = 0.5
    depth = render_depth(odom_T_body @ DEPTH_SOURCES["frontleft_depth"], ground_plane_caster(0.0))
    assert depth.shape == (240, 424) and depth.dtype == np.uint16
    assert (depth == 0).mean() < 0.6  # the upper part of the image sees no ground within range
    assert depth[-1].min() > 0  # bottom row sees the ground close by
    assert depth[-1].mean() < depth[depth.shape[0] // 2].mean()  # nearer at the bottom


def test_lease_rules() -> None:
    core = FakeSpotCore(open_fake_backend())
    core.lease_owner = "me"
    seq = core.lease_sequence()
    assert core.lease_check(core.lease_epoch, [seq[0], 7], "body") == "STATUS_OK"
    assert core.lease_check("other-epoch", seq, "body") == "STATUS_WRONG_EPOCH"
    core.revoke_lease("tablet")
    assert core.lease_check(core.lease_epoch, [seq[0], 8], "body") == "STATUS_OLDER"
    assert core.lease_check(core.lease_epoch, [], "body") == "STATUS_INVALID_LEASE"
    with pytest.raises(AssertionError):
        assert core.lease_check(core.lease_epoch, seq, "arm") == "STATUS_OK"
