import pytest

import mergeplan

# A small search budget: the planner's trials in these tests stay fast, and a query budget
# keeps them deterministic.
QUICK = {"planner.max_queries": 40}


@pytest.fixture
def quick_config() -> mergeplan.Config:
    return mergeplan.Config(set=QUICK)
