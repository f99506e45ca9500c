"""mesocrete lab service: FastAPI backend over the SQL archive and the RQ queue.

The backend never imports the solver: it validates a SpecimenSpec, archives it and
enqueues ``worker.jobs.run_simulation`` by name (DESIGN §1).
"""
