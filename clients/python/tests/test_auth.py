"""A shared demd: TLS (a CA made here with the openssl CLI) and --tokens (mode 600)."""
import subprocess

import pytest

import tumbler_dem
from conftest import Demd, tiny_spec

ALICE = "alice-token-0123456789"
BOB = "bob-token-0123456789ab"


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """(address, CA file) of a demd with TLS for 127.0.0.1 and the tokens of alice and bob."""
    d = tmp_path_factory.mktemp("shared")
    openssl = [
        "openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 2 "
        "-subj /CN=test-ca",
        "openssl req -newkey rsa:2048 -nodes -keyout server.key -out server.csr "
        "-subj /CN=127.0.0.1",
        "printf 'subjectAltName=IP:127.0.0.1,DNS:localhost' > san.ext",
        "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial "
        "-out server.pem -days 2 -extfile san.ext",
    ]
    subprocess.run(" && ".join(openssl), shell=True, cwd=d, check=True, capture_output=True)
    tokens = d / "tokens"
    tokens.write_text(f"{ALICE} alice user\n{BOB} bob user\n")
    tokens.chmod(0o600)
    server = Demd(d / "data", "--tokens", str(tokens), "--tls-cert", str(d / "server.pem"),
                  "--tls-key", str(d / "server.key"), workers=1)
    yield server.address, str(d / "ca.pem")
    server.stop()


def test_tokens_and_owners_over_tls(shared, monkeypatch):
    address, ca = shared
    monkeypatch.delenv("DEMCTL_TOKEN", raising=False)
    with tumbler_dem.Client(address, ca=ca) as anonymous:
        with pytest.raises(tumbler_dem.UnauthenticatedError):
            anonymous.list()
    with tumbler_dem.Client(address, token="not-a-token-000000000", ca=ca) as stranger:
        with pytest.raises(tumbler_dem.UnauthenticatedError):
            stranger.submit(**tiny_spec())

    monkeypatch.setenv("DEMCTL_TOKEN", ALICE)  # as demctl, the token may come from the environment
    with tumbler_dem.Client(address, ca=ca) as alice, \
            tumbler_dem.Client(address, token=BOB, ca=ca) as bob:
        job = alice.submit(**tiny_spec(sample_revolutions=20, name="alice's"))
        assert job.owner == "alice"
        assert job.id in [j.id for j in alice.list()]
        # To bob the job does not exist.
        with pytest.raises(tumbler_dem.NotFoundError):
            bob.job(job.id)
        assert job.id not in [j.id for j in bob.list()]
        with pytest.raises(tumbler_dem.InvalidArgumentError):
            bob.list(owner="alice")
        assert job.cancel().wait(timeout=60).state is tumbler_dem.JobState.CANCELLED
