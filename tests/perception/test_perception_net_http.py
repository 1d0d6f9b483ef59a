"""The HTTP client layer: retries, Retry-After, no retry on 4xx, timeouts, refused connections, redaction."""

from __future__ import annotations

import email.utils
import random
import time

import pytest

from plantorv.errors import EndpointError
from plantorv.net.http import HttpJsonClient, RetryPolicy, parse_retry_after, redact
from tests.perception.netfixtures import FakeServer, Reply, free_port, sequence

FAST = RetryPolicy(max_retries=3, backoff_base_s=0.001, backoff_max_s=0.004, retry_after_cap_s=0.5)


def client(url: str, sleeps: list[float] | None = None, **kw: object) -> HttpJsonClient:
    rec = sleeps if sleeps is not None else []
    c = HttpJsonClient(base_url=url, what="test endpoint", retry=kw.pop("retry", FAST), timeout_s=kw.pop("timeout_s", 1.0),
                       sleep=rec.append, **kw)  # type: ignore[arg-type]
    c.setup()
    return c


def test_retry_after_seconds_date_and_garbage() -> None:
    assert parse_retry_after("3") == 3.0
    assert parse_retry_after(" 0.25 ") == 0.25
    now = time.time()
    date = email.utils.formatdate(now + 30, usegmt=True)
    assert parse_retry_after(date, now=now) == pytest.approx(30, abs=1.01)
    assert parse_retry_after(email.utils.formatdate(now - 100, usegmt=True), now=now) == 0.0
    assert parse_retry_after("soon") is None
    assert parse_retry_after(None) is None


def test_backoff_grows_and_is_capped_with_jitter() -> None:
    p = RetryPolicy(backoff_base_s=1.0, backoff_max_s=5.0)
    rng = random.Random(1)
    delays = [[p.delay(i, rng) for _ in range(50)] for i in range(5)]
    assert all(0.5 <= d <= 1.0 for d in delays[0])
    assert all(2.0 <= d <= 4.0 for d in delays[2])
    assert all(2.5 <= d <= 5.0 for d in delays[4])  # capped
    assert len(set(delays[2])) > 10  # jittered


@pytest.mark.parametrize("status", [500, 502, 503, 504, 529, 408])
def test_5xx_is_retried_then_succeeds(status: int) -> None:
    with FakeServer(sequence(Reply(status, {"error": "busy"}), Reply(200, {"ok": 1}))) as srv:
        sleeps: list[float] = []
        c = client(srv.url, sleeps)
        assert c.post_json("/x", {"a": 1}) == {"ok": 1}
        assert len(srv.requests) == 2 and len(sleeps) == 1
        assert srv.requests[0].body == {"a": 1}


def test_429_honours_retry_after_seconds_and_caps_it() -> None:
    script = sequence(Reply(429, {}, {"Retry-After": "0.2"}), Reply(429, {}, {"Retry-After": "1000"}), Reply(200, {"ok": 2}))
    with FakeServer(script) as srv:
        sleeps: list[float] = []
        assert client(srv.url, sleeps).post_json("/x", {}) == {"ok": 2}
        assert sleeps == [0.2, 0.5]  # the second is capped at retry_after_cap_s


def test_429_with_http_date_and_without_header() -> None:
    date = email.utils.formatdate(time.time() + 0.3, usegmt=True)
    script = sequence(Reply(429, {}, {"Retry-After": date}), Reply(429, {}), Reply(200, {"ok": 3}))
    with FakeServer(script) as srv:
        sleeps: list[float] = []
        assert client(srv.url, sleeps).post_json("/x", {}) == {"ok": 3}
        assert 0.0 <= sleeps[0] <= 0.5  # from the date (capped)
        assert 0.0005 <= sleeps[1] <= 0.004  # plain backoff


def test_4xx_is_not_retried_and_names_the_url() -> None:
    with FakeServer(sequence(Reply(404, {"error": "no such model"}))) as srv:
        sleeps: list[float] = []
        with pytest.raises(EndpointError) as ei:
            client(srv.url, sleeps).post_json("/chat/completions", {})
        assert len(srv.requests) == 1 and sleeps == []
        msg = str(ei.value)
        assert "404" in msg and f"{srv.url}/chat/completions" in msg and "\n" not in msg


def test_persistent_5xx_gives_up_after_the_retries() -> None:
    with FakeServer(sequence(Reply(503, {}))) as srv:
        with pytest.raises(EndpointError, match=r"503 .*gave up after 4 attempts"):
            client(srv.url).post_json("/x", {})
        assert len(srv.requests) == 4


def test_timeout_is_retried_and_reported() -> None:
    with FakeServer(sequence(Reply(200, {"late": True}, delay_s=0.6))) as srv:
        c = client(srv.url, timeout_s=0.15, retry=RetryPolicy(max_retries=1, backoff_base_s=0.001, backoff_max_s=0.001))
        with pytest.raises(EndpointError, match=r"timed out after 0.15 s.*gave up after 2 attempts.*check the endpoint"):
            c.post_json("/x", {})
        assert len(srv.requests) == 2


def test_slow_then_fast_recovers_after_a_timeout() -> None:
    with FakeServer(sequence(Reply(200, {"late": 1}, delay_s=0.5), Reply(200, {"fast": 1}))) as srv:
        assert client(srv.url, timeout_s=0.15).post_json("/x", {}) == {"fast": 1}


def test_connection_refused_is_one_line_with_a_hint() -> None:
    url = f"http://127.0.0.1:{free_port()}"
    with pytest.raises(EndpointError) as ei:
        client(url, hint="check --endpoint").get_json("/health")
    msg = str(ei.value)
    assert "unreachable" in msg and url in msg and "check --endpoint" in msg and "\n" not in msg


def test_success_body_that_is_not_json_is_an_error() -> None:
    with FakeServer(sequence(Reply(200, "<html>proxy login</html>"))) as srv, pytest.raises(EndpointError, match="not JSON"):
        client(srv.url).post_json("/x", {})


def test_secret_echoed_by_the_server_is_redacted() -> None:
    secret = "sk-test-SECRET-123"
    with FakeServer(sequence(Reply(401, {"error": f"Incorrect API key provided: {secret}"}))) as srv:
        c = client(srv.url, headers={"Authorization": f"Bearer {secret}"}, secrets=(secret,))
        with pytest.raises(EndpointError) as ei:
            c.post_json("/x", {})
        assert secret not in str(ei.value) and "***" in str(ei.value)
        assert srv.requests[0].headers["authorization"] == f"Bearer {secret}"
    assert redact("a KEY b KEY", ["KEY"]) == "a *** b ***"


def test_request_before_open_is_an_error() -> None:
    c = HttpJsonClient(base_url="http://127.0.0.1:9", what="x")
    with pytest.raises(EndpointError, match="setup"):
        c.get_json("/")
