"""The contract (issue 12 item 8): what the console answers is what its OpenAPI document says.

Models are generated from the served ``/openapi.json`` with a standard generator
(datamodel-code-generator, into ``tmp_path``, strict about undeclared fields), then a job
flow and three error cases go through them; every response is also checked against the
document by schemathesis. Before the problem model, the first error a generated client read
failed: bodies were ``{"kind", "detail"}`` while the document declared ``HTTPValidationError``.
"""

from __future__ import annotations

import asyncio
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import httpx
import pytest
import schemathesis
from datamodel_code_generator import DataModelType, InputFileType, generate

from server.api.problems import PROBLEM_MEDIA_TYPE
from tests.server.api.conftest import auth
from tests.server.jobs.conftest import TEST_STATIONS, job_settings, running_console, write_test_map

#: Job states in which the robot has taken the job and is on its way (or has arrived).
UNDER_WAY = {"to_pickup", "loading", "to_dropoff", "unloading", "done"}


def generated_models(doc: dict[str, Any], directory: Path) -> ModuleType:
    """The document's schemas as pydantic models, generated into ``directory`` and imported."""
    out = directory / "carga_models.py"
    generate(
        doc,
        input_file_type=InputFileType.OpenAPI,
        output=out,
        output_model_type=DataModelType.PydanticV2BaseModel,
        extra_fields="forbid",  # a field the document does not declare is a failure
        formatters=[],
    )
    spec = importlib.util.spec_from_file_location("carga_models", out)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["carga_models"] = module  # pydantic resolves forward references through it
    spec.loader.exec_module(module)
    return module


class Contract:
    """Requests through the generated models, each response checked against the document."""

    def __init__(self, client: httpx.AsyncClient, doc: dict[str, Any], models: ModuleType):
        self.client, self.models = client, models
        self.schema = schemathesis.openapi.from_dict(doc)

    async def call(
        self, operation_id: str, method: str, path: str, role: str | None, **kwargs: Any
    ) -> httpx.Response:
        headers = {**(auth(role) if role else {}), **kwargs.pop("headers", {})}
        response = await self.client.request(method, path, headers=headers, **kwargs)
        self.schema.find_operation_by_id(operation_id).validate_response(response)
        return response

    def problem(self, response: httpx.Response, status: int, kind: str) -> Any:
        """The response read as the generated ``Problem``, with the status and kind expected."""
        assert response.status_code == status, response.text
        assert response.headers["content-type"] == PROBLEM_MEDIA_TYPE
        problem = self.models.Problem.model_validate(response.json())
        assert (problem.status, problem.kind) == (status, kind), problem
        assert problem.type == f"urn:carga:problem:{kind}"
        assert problem.instance == response.request.url.path
        return problem


@pytest.fixture
async def contract(tmp_path: Path) -> Any:
    settings = job_settings(tmp_path / "data", write_test_map(tmp_path / "map", TEST_STATIONS))
    async with running_console(settings) as (_, client):
        doc = (await client.get("/openapi.json")).json()
        yield Contract(client, doc, generated_models(doc, tmp_path))


async def test_a_job_flow_reads_through_the_generated_models(contract: Contract) -> None:
    c, models = contract, contract.models
    r = await c.call("create_job", "POST", "/api/v1/jobs", "mes",
                     json={"pickup": "a", "dropoff": "b", "external_id": "mes-7"})  # fmt: skip
    assert r.status_code == 201, r.text
    job = models.JobPublic.model_validate(r.json())
    assert (job.pickup, job.dropoff, job.external_id) == ("a", "b", "mes-7")
    again = await c.call("create_job", "POST", "/api/v1/jobs", "mes",
                         json={"pickup": "a", "dropoff": "b", "external_id": "mes-7"})  # fmt: skip
    assert again.status_code == 200 and models.JobPublic.model_validate(again.json()).id == job.id
    for _ in range(1500):  # 30 s of wall time at most
        r = await c.call("get_job", "GET", f"/api/v1/jobs/{job.id}", "viewer")
        job = models.JobPublic.model_validate(r.json())
        if job.state.value in UNDER_WAY:
            break
        await asyncio.sleep(0.02)
    assert job.state.value in UNDER_WAY, job
    page = await c.call("list_jobs", "GET", "/api/v1/jobs", "viewer")
    assert [j.id for j in models.JobsPublic.model_validate(page.json()).items] == [job.id]


async def test_three_errors_read_as_problems_through_the_generated_models(
    contract: Contract,
) -> None:
    c = contract
    body = {"pickup": "a", "dropoff": "b"}
    unauthorized = await c.call("create_job", "POST", "/api/v1/jobs", None, json=body)
    c.problem(unauthorized, 401, "Unauthorized")
    assert unauthorized.headers["www-authenticate"] == "Bearer"
    invalid = await c.call("create_job", "POST", "/api/v1/jobs", "mes",
                           json={**body, "payload_kg": -1, "priority": 10**7})  # fmt: skip
    problem = c.problem(invalid, 422, "ValidationError")
    bad = {e.field: e.limit for e in problem.errors}
    assert bad == {"body.payload_kg": ">= 0.0", "body.priority": "<= 1000000"}
    missing = await c.call("get_job", "GET", "/api/v1/jobs/987654", "viewer")
    assert "987654" in c.problem(missing, 404, "JobNotFound").detail


async def test_edge_and_framework_errors_are_problems_too(contract: Contract) -> None:
    c = contract
    wrong_host = await c.call("get_robot", "GET", "/api/v1/robot", "viewer",
                              headers={"Host": "evil.example"})  # fmt: skip
    assert "CARGA_TRUSTED_HOSTS" in c.problem(wrong_host, 400, "UntrustedHost").detail
    forbidden = await c.call("create_job", "POST", "/api/v1/jobs", "operator",
                             json={"pickup": "a", "dropoff": "b"})  # fmt: skip
    assert "operator" in c.problem(forbidden, 403, "Forbidden").detail
    unknown_path = await c.client.get("/api/v1/nowhere", headers=auth("viewer"))
    c.problem(unknown_path, 404, "NotFound")
    wrong_method = await c.client.delete("/api/v1/robot", headers=auth("admin"))
    c.problem(wrong_method, 405, "MethodNotAllowed")
    assert wrong_method.headers["allow"] == "GET"
