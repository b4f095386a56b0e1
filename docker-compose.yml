# A fleet of two consoles sharing one jobs queue in PostgreSQL. Each console drives its own
# simulated P3-DX on the warehouse map; a job posted to either console is carried by whichever
# robot is free first (claims use SELECT … FOR UPDATE SKIP LOCKED, so no job is taken twice).
#
#   docker compose up --build
#   curl -H 'Authorization: Bearer mes-change-me' http://127.0.0.1:8001/api/v1/stations
#
# Change the tokens (CARGA_TOKENS) before exposing the ports beyond this machine.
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
    CARGA_DATABASE_URL: postgresql://carga:carga@db:5432/carga
    CARGA_TOKENS: ${CARGA_TOKENS:-mes:mes-change-me,operator:operator-change-me,viewer:viewer-change-me}
    CARGA_DATA_DIR: /data
    CARGA_SCENE_EMBED: relay  # the 3-D scene through the console's own port

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: carga
      POSTGRES_PASSWORD: carga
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
