# The carga console (used by docker-compose.yml). Build: docker build -t carga:local .
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md LICENSE ./
COPY core core
COPY server server
COPY web web
COPY maps maps
# editable: the default maps (maps/) are found beside the code
RUN pip install --no-cache-dir -e .
# compile the numba kernels into the image, so that a container does not compile them at its first start
RUN carga warmup
ENV CARGA_DATA_DIR=/data
EXPOSE 8000
CMD ["carga", "serve", "--host", "0.0.0.0", "--port", "8000", "--map", "maps/warehouse.yaml"]
