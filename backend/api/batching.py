"""Concurrent calls of a blocking batch function, coalesced (group commit).

``Coalesced(fn)``: each ``await coalesced(item)`` joins the items waiting; one batch at a
time goes to the thread pool as ``fn(items) -> answers`` (one answer per item, in order;
an answer that is an exception is raised to its caller), and the items that arrive
meanwhile make the next batch. A call alone is a batch of one, run at once; under load
the thread-pool hop, the transaction and the round trips are shared by many requests,
and the event loop is not left contending for the GIL with dozens of pool threads.
Used from the event loop only (no locks).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from typing import Generic, TypeVar

from starlette.concurrency import run_in_threadpool

Item = TypeVar("Item")
Answer = TypeVar("Answer")

#: Most items handed to one call of the batch function.
MAX_BATCH = 64


class Coalesced(Generic[Item, Answer]):
    def __init__(self, fn: Callable[[list[Item]], Sequence[Answer | BaseException]],
                 max_batch: int = MAX_BATCH):
        self._fn, self._max_batch = fn, max_batch
        self._waiting: list[tuple[Item, asyncio.Future]] = []
        self._running = False
        self._task: asyncio.Task | None = None   # held: the loop keeps only a weak one

    async def __call__(self, item: Item) -> Answer:
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        self._waiting.append((item, future))
        if not self._running:
            self._running = True
            self._task = loop.create_task(self._run_all())
        answer = await future
        if isinstance(answer, BaseException):
            raise answer
        return answer

    async def _run_all(self) -> None:
        try:
            while self._waiting:
                batch = self._waiting[:self._max_batch]
                self._waiting = self._waiting[self._max_batch:]
                try:
                    answers = await run_in_threadpool(self._fn, [item for item, _ in batch])
                except Exception as exc:  # noqa: BLE001 - handed to every caller of the batch
                    answers = [exc] * len(batch)
                for (_, future), answer in zip(batch, answers, strict=True):
                    if not future.done():       # a caller whose client went away
                        future.set_result(answer)
        finally:
            self._running = False
