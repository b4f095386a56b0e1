# A fleet of two consoles sharing one jobs queue in PostgreSQL. Each console drives its own
# simulated P3-DX on the warehouse map; a job posted to either console is carried by whichever
# robot is free first (claims use SELECT … FOR UPDATE SKIP LOCKED, so no job is taken twice).
#
# Each console holds the jobs it runs by a lease it renews every few seconds: a console that
# dies loses its job to the other one about 15 s later, which resumes it from its current leg.
# Keep the CARGA_CONSOLE_IDs distinct: a second console with a taken id waits and says so.
#
# The tokens and the database password are read from a file `.env` beside this one, which
# you create (it is not in the repository; see the README, "Running a fleet"):
#
#   CARGA_TOKENS=mes:<random>,operator:<random>,viewer:<random>
#   POSTGRES_PASSWORD=<random>
#
# with each <random> from `openssl rand -hex 24` (hex: the password sits inside a URL).
#
#   docker compose up --build
#   curl -H 'Authorization: Bearer <the mes token>' http://127.0.0.1:8001/api/v1/stations
x-console: &console
  build: .
  image: carga:local
  depends_on:
    db:
      condition: service_healthy
  restart: unless-stopped
  command: ["carga", "serve", "--host", "0.0.0.0", "--port", "8000",
            "--map", "maps/warehouse.yaml", "--sim-speed", "1"]
  environment: &console-env
    CARGA_DATABASE_URL: postgresql://carga:${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env (README, Running a fleet)}@db:5432/carga
    CARGA_TOKENS: ${CARGA_TOKENS:?set CARGA_TOKENS in .env (README, Running a fleet)}
    CARGA_DATA_DIR: /data
    CARGA_SCENE_EMBED: relay  # the 3-D scene through the console's own port

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: carga
      POSTGRES_PASSWORD: ${POSTGRES_PASSWORD:?set POSTGRES_PASSWORD in .env (README, Running a fleet)}
      POSTGRES_DB: carga
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U carga -d carga"]
      interval: 2s
      timeout: 3s
      retries: 30

  console-a:
    <<: *console
    environment:
      <<: *console-env
      CARGA_CONSOLE_ID: robot-a
    ports:
      - "127.0.0.1:8001:8000"
    volumes:
      - data-a:/data

  console-b:
    <<: *console
    environment:
      <<: *console-env
      CARGA_CONSOLE_ID: robot-b
    ports:
      - "127.0.0.1:8002:8000"
    volumes:
      - data-b:/data

volumes:
  pgdata:
  data-a:
  data-b:
