# Image of the backend and the worker (docker-compose.yml).
FROM python:3.11-slim
WORKDIR /app
ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
COPY pyproject.toml README.md* ./
COPY mesocrete ./mesocrete
COPY backend ./backend
COPY worker ./worker
COPY frontend ./frontend
RUN pip install -e '.[service]' && mkdir -p /app/data /numba-cache
EXPOSE 8000
CMD ["python", "-m", "backend.migrate"]
