"""athena_ros: real-time digital twin of a well-intervention string.

>>> from athena_ros import load_scenario, simulate
>>> result = simulate(load_scenario("config/scenarios/cable_pickup_stuck_tool.yaml"))
>>> result.time, result["surface.tension"]          # s, N
"""

from athena_ros.errors import AthenaError, BagError, ConvergenceError, ScenarioError

__all__ = ["AthenaError", "BagError", "ConvergenceError", "ScenarioError", "load_scenario", "simulate"]


def __getattr__(name: str) -> object:
    """``load_scenario`` and ``simulate`` on first use, so that ``import athena_ros`` stays cheap.

    Importing the submodule ``athena_ros.simulate`` makes the import system set the package
    attribute ``simulate`` to that module; the function is bound over it here, once, so that
    ``from athena_ros import load_scenario, simulate`` always gives the function (the module
    stays reachable as ``sys.modules["athena_ros.simulate"]`` and by ``from athena_ros.simulate import``).
    """
    if name == "load_scenario":
        from athena_ros.scenario import load_scenario

        value: object = load_scenario
    elif name == "simulate":
        from athena_ros.simulate import simulate

        value = simulate
    else:
        raise AttributeError(name)
    globals()[name] = value
    return value
