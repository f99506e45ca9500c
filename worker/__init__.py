"""RQ worker of the mesocrete lab service: ``python -m worker``; jobs in ``worker.jobs``."""
