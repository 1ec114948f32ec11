"""Every bus key of a mission, built in one place.

Keys are relative to the mission: on Zenoh they live under ``hrt/<mission>/`` (``comms.zenoh_bus`` adds the
prefix), in process they are used as they are. A key chunk is a robot id, a team name or a kind; ids must be
one chunk (no ``/``, ``*``, ``$``, ``#``, ``?`` and not empty), which :func:`check_chunk` enforces.

==============================  ==========================================  ===========================
key                             what                                        who publishes
==============================  ==========================================  ===========================
``robot/<id>/state``            pose, velocity, energy, needs, mode, task   each robot, at a fixed rate
``robot/<id>/tree``             behaviour tree snapshot                     each robot, on change, 10 s
``robot/<target>/cmd``          operator command (target: id, kind, all)    console or any tool
``robot/<id>/ack``              accepted / rejected / done                  each robot
``robot/<id>/step``             lockstep: one decision tick (query)         each robot answers
``robot/<id>/task``             a task for a person (or withdrawn)          the needs arbiter
``robot/<id>/fault``            a scripted fault played live                the world service
``team/<team>/victims/<id>``    victims a robot newly sensed                robots
``team/<team>/bid``             task bids                                   robots
``team/<team>/awards``          auction results                             the team's market
``team/<team>/release``         tasks given back or done                    robots
``team/conflicts``              collision conflict groups                   the world's monitor
``team/assignment``             who is in which team                        the team former / arbiter
``team/arbiter``                why the arbiter formed each team            the needs arbiter
``human/<id>/state``            a person's position, needs, activity        the person (or its model)
``human/<id>/request``          a person asks the robots for help           the person, the console
``human/<id>/reply``            refused / assigned / served                 the arbiter, the robots
``world/constants``             mission constants (query)                   world service
``world/sense``                 what a robot's sensors see (query)          world service
``world/rule/<id>``             a robot's pick up, drop off, ... (query)    world service
``world/score``                 rescued so far, per robot                   world service
``world/start``                 epoch and speed of mission time (and query) world service
``world/end``                   the mission is over, final score            world service
``world/clock/tick``            lockstep: advance to a step                 world service
``world/clock/done/<id>``       lockstep: a node finished a step            each node
``log``                         mission events                              world service
``alive/<id>``                  liveliness token                            every node
==============================  ==========================================  ===========================
"""

from __future__ import annotations

_FORBIDDEN = set("/*$#?")


def check_chunk(name: str, what: str = "id") -> str:
    """``name`` if it can be one chunk of a key, else ValueError naming it."""
    # no whitespace anywhere: the console splits its lines on it, so an id with a space could never be typed
    if not name or any(c in _FORBIDDEN or c.isspace() for c in name):
        raise ValueError(f"{what} {name!r} cannot be part of a bus key (no '/', '*', '$', '#', '?', spaces or empty)")
    return name


def mission_prefix(mission: str) -> str:
    return f"hrt/{check_chunk(mission, 'mission name')}"


# -- robots ------------------------------------------------------------------------------------------------

def robot_state(robot_id: str) -> str:
    return f"robot/{robot_id}/state"


def robot_tree(robot_id: str) -> str:
    return f"robot/{robot_id}/tree"


def robot_cmd(target: str) -> str:
    """Commands for one robot (its id), every robot of a kind (``carrier``...) or ``all``."""
    return f"robot/{target}/cmd"


def robot_ack(robot_id: str) -> str:
    return f"robot/{robot_id}/ack"


def robot_step(robot_id: str) -> str:
    """Lockstep over the bus: the world service asks the robot to decide one tick (a query)."""
    return f"robot/{robot_id}/step"


def robot_task(robot_id: str) -> str:
    return f"robot/{robot_id}/task"


def robot_fault(robot_id: str) -> str:
    return f"robot/{robot_id}/fault"


ALL_STATES = "robot/*/state"
ALL_TREES = "robot/*/tree"
ALL_ACKS = "robot/*/ack"
ALL_COMMANDS = "robot/*/cmd"
ALL_TASKS = "robot/*/task"

# -- teams -------------------------------------------------------------------------------------------------


def team_victims(team: str, sender: str) -> str:
    return f"team/{team}/victims/{sender}"


def team_bid(team: str) -> str:
    return f"team/{team}/bid"


def team_awards(team: str) -> str:
    return f"team/{team}/awards"


def team_release(team: str) -> str:
    return f"team/{team}/release"


ALL_VICTIM_REPORTS = "team/*/victims/*"
ALL_AWARDS = "team/*/awards"
CONFLICTS = "team/conflicts"
ASSIGNMENT = "team/assignment"
ARBITER = "team/arbiter"

# -- people ------------------------------------------------------------------------------------------------


def human_state(human_id: str) -> str:
    return f"human/{human_id}/state"


def human_request(human_id: str) -> str:
    return f"human/{human_id}/request"


def human_reply(human_id: str) -> str:
    return f"human/{human_id}/reply"


ALL_HUMAN_STATES = "human/*/state"
ALL_HUMAN_REQUESTS = "human/*/request"
ALL_HUMAN_REPLIES = "human/*/reply"

# -- the world service -------------------------------------------------------------------------------------

WORLD_CONSTANTS = "world/constants"
WORLD_SENSE = "world/sense"
ALL_WORLD_RULES = "world/rule/*"
WORLD_SCORE = "world/score"
WORLD_START = "world/start"
WORLD_END = "world/end"
CLOCK_TICK = "world/clock/tick"


def world_rule(robot_id: str) -> str:
    """Where a robot asks a rule of the world: its own key, so that the router can let a robot's login ask
    rules only for its own robots (comms.zenoh_auth)."""
    return f"world/rule/{check_chunk(robot_id)}"


def clock_done(node_id: str) -> str:
    return f"world/clock/done/{node_id}"


ALL_CLOCK_DONE = "world/clock/done/*"

# -- everyone ----------------------------------------------------------------------------------------------

LOG = "log"


def alive(node_id: str) -> str:
    return f"alive/{node_id}"


ALL_ALIVE = "alive/*"
