"""backend.api.batching.Coalesced: concurrent calls share batches, each caller gets its
own answer (or its own exception), a lone call runs at once, and a failing batch fails
only its own callers."""

from __future__ import annotations

import asyncio
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

from backend.api.batching import Coalesced


def _run(coroutine):
    """asyncio.run in a thread of its own: the browser tests' Playwright keeps an event
    loop running in the main thread for the whole session."""
    with ThreadPoolExecutor(1) as thread:
        return thread.submit(asyncio.run, coroutine).result()


def test_concurrent_calls_share_batches_and_keep_their_answers():
    batches: list[list[int]] = []
    loop_thread: list[threading.Thread] = []

    def square_all(items: list[int]) -> list[int]:
        assert threading.current_thread() is not loop_thread[0]  # in the thread pool
        batches.append(items)
        return [k * k for k in items]

    async def main():
        loop_thread.append(threading.current_thread())
        square = Coalesced(square_all, max_batch=16)
        return await asyncio.gather(*(square(k) for k in range(100)))

    assert _run(main()) == [k * k for k in range(100)]
    assert sorted(k for batch in batches for k in batch) == list(range(100))
    assert len(batches) < 100 and max(map(len, batches)) <= 16
    assert batches[0] == list(range(16))  # in the order of the calls


def test_a_lone_call_is_a_batch_of_one():
    batches: list[list[str]] = []

    async def main():
        echo = Coalesced(lambda items: batches.append(items) or items)
        return [await echo("a"), await echo("b")]

    assert _run(main()) == ["a", "b"] and batches == [["a"], ["b"]]


def test_an_answer_that_is_an_exception_is_raised_to_its_caller_only():
    def check(items: list[int]) -> list[object]:
        return [ValueError(f"odd {k}") if k % 2 else k for k in items]

    async def main():
        checked = Coalesced(check)
        return await asyncio.gather(*(checked(k) for k in range(6)), return_exceptions=True)

    answers = _run(main())
    assert answers[0::2] == [0, 2, 4]
    assert [str(a) for a in answers[1::2]] == ["odd 1", "odd 3", "odd 5"]


def test_a_failing_batch_fails_its_callers_and_the_next_batch_still_runs():
    calls = 0

    def flaky(items: list[int]) -> list[int]:
        nonlocal calls
        calls += 1
        if calls == 1:
            raise RuntimeError("database down")
        return items

    async def main():
        echo = Coalesced(flaky)
        first = asyncio.ensure_future(echo(1))
        await asyncio.sleep(0)                # the first batch is on its way
        rest = [asyncio.ensure_future(echo(k)) for k in (2, 3)]
        with pytest.raises(RuntimeError, match="database down"):
            await first
        return await asyncio.gather(*rest)

    assert _run(main()) == [2, 3]
