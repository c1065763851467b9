"""The explorer's settings (`ExplorerConfig`, every tunable with its unit), its states and
what one step returns (`ExplorerStatusData`, `Decision`); `explorer.Explorer` decides."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sar_explore.coordination import COORDINATION_MODES
from sar_explore.path_cost import CostConfig
from sar_explore.path_follower import Command, FollowerConfig
from sar_explore.percolator import PercolatorConfig
from sar_explore.utility import UtilityWeights

STRATEGIES = ("percolator", "nearest_frontier", "utility")
COST_MODELS = ("wavefront", "manhattan")
LEAVE_SCORES = ("gain", "utility")  # leave_score: U_I alone (4.1.2) or U_I - U_C (eq. 4.8)
PARTITION_SITES = ("goal", "position")  # partition_by: mates' goals (line) or positions (path)

# Explorer states (sar_interfaces/ExplorerStatus.state).
IDLE, EXPLORING, LEAVING, TO_VICTIM, VICTIM_REACHED, EXPLORED, RECOVERING_STATE, STANDBY = (
    "idle", "exploring", "leaving", "to_victim", "victim_reached", "explored", "recovering",
    "standby")


class ExplorerError(ValueError):
    """Bad configuration or input to the explorer (the input is dropped, state unchanged)."""


@dataclass(frozen=True)
class ExplorerConfig:
    """Every tunable of the explorer (units in brackets). Sub-configs carry their own.

    Attributes:
        strategy: "percolator" | "nearest_frontier" | "utility".
        cost_model: "wavefront" (true path cost, default) | "manhattan" (eq. 4.11).
        region_radius [m]: half side of the square R of eq. 4.9.
        min_frontier_extent [m]: frontier groups spanning less are dropped (4.1.2); NaN =
            2 x (robot radius + inflation margin), the robot's inflated diameter.
        weights: U_I / U_C weights and team reduction (eq. 4.8).
        team_goal_radius [m]: radius this robot announces around its own goal.
        goal_tolerance [m]: a frontier goal is reached within this distance.
        frontier_reach [m]: a frontier cell counts as reachable when a reachable
            traversable cell lies within this distance (frontiers beside obstacles or in
            gaps narrower than the robot are looked into from there).
        min_goal_gain [bits]: a goal whose U_I fell below this is used up (seen), reselect.
        replan_period [s]: re-plan the path and re-evaluate goals at least this often.
        idle_replan_period [s]: with no goal ("explored", or the last plan failed) look for
            one at most this often (a new map still triggers it at once): planning at every
            step of a robot with nothing to do held a lockstep mission at 1.7x real time
            instead of 2.7x.
        switch_margin [bits]: a new frontier replaces the current goal only if its utility
            is higher by this much (no dithering between near-equal goals).
        goal_keep_radius [m]: frontier cells this close to the current goal count as the
            same target when goals are re-evaluated.
        progress_timeout [s], progress_min [m]: the remaining path cost must drop by
            progress_min within progress_timeout or the goal is blacklisted.
        progress_region_radius [m]: a goal set within this of the current goal inherits
            its progress clock and lowest path cost, and a timeout blacklists every goal that
            shared the clock (0: each goal cell has its own clock, the rule before issue 17).
        blacklist_radius [m], blacklist_timeout [s]: blacklisted goals block candidates
            within the radius for the timeout.
        blacklist_growth: a spot blacklisted again (within blacklist_radius of one
            blacklisted before) stays blacklisted this many times as long as the last time
            (>= 1; 1 = always blacklist_timeout, the rule before issue 17): a frontier given
            up on again after its blacklist expired is not retried at a fixed period for the
            rest of the mission.
        max_recoveries: follower recoveries on one goal before it is blacklisted.
        blocked_passage_memory [s]: a second follower recovery on an exploration path where
            one began before marks the spot ahead of the robot as not traversable on the
            decision grid for this long (`goal_memory.BlockedPassages`); 0 = off (default:
            at 120 s, 120 paired bench missions were not significantly faster, median 1.015,
            p 0.53; `docs/results/bench_team/blocked_passages/`).
        narrow_fallback: with no reachable frontier, plan once more without the inflation
            margin and with unknown cells passable at a cost before reporting "explored".
        leave_hysteresis: P_find must exceed threshold + this to stop leaving.
        leave_min_distance [m]: while leaving, candidates closer than this are skipped when
            farther ones exist (leave the crowded region, not circle in it).
        crowded_radius [m], crowded_memory [s], crowded_gain_factor: where the percolator
            fired, a disc of this radius (NaN = the sensing range S_max, the half-width of
            the band eq. 4.12 judged) is remembered as crowded for `crowded_memory`
            seconds; frontier gains inside it are multiplied by the factor (0..1) and the
            robot stops leaving only once outside every such disc -- so it does not turn
            straight back into the region it just decided to leave.
        trail_traversable: cells the robot's centre has passed through (its own trail,
            estimated poses) stay traversable for the planner even where the inflated
            obstacles close them: the robot demonstrably fits there. Without it a robot
            that slipped through a gap just wider than itself, which the inflation (radius
            + margin) then closes, is walled into a pocket and reports "explored".
        use_cluster_estimate, cluster_radius [m], cluster_weight: the optional percolation-
            cluster factor on U_I (`percolation_cluster`).
        percolator_period [s]: P_find is re-evaluated at most this often.
        victim_approach_distance [m]: within this (estimated) distance of a victim drive
            straight at it; the simulator's "reached" flag ends the mission.
        victim_progress_timeout [s]: a victim approach whose distance to the victim has not
            fallen by progress_min within this long (a victim seen through a gap it cannot
            be reached by from this side: plan, safety stop, recovery, again) sets the
            victim aside: for victim_retry_after the robot explores (no victim claim, so
            team mates do not stand down), which maps other ways in, then approaches again.
            0 = never.
        global_map_timeout [s]: a merged map older than this is ignored.
        team_goal_timeout [s]: team mates' goals older than this are forgotten.
        team_partition, partition_share: with coordination "utility_reduction", frontiers
            nearer (straight line) to a team mate's announced goal than to this robot count
            as covered by that team mate to this share (0..1; their gain is cut by
            team_reduction x share): the team splits the frontiers like a Voronoi partition
            instead of only around the goals' radius. With "assignment" the same share
            applies to frontiers a team mate is nearer to by path (`coordination`).
        partition_by: with "utility_reduction", the Voronoi split's sites: "goal" (team
            mates' announced goals, straight line) or "position" (where team mates in contact
            announced they are, by path cost on this robot's decision map, one wavefront per
            team mate): a frontier on the far side of a wall from a mate's goal is not its,
            and a frontier beside a mate that has not chosen a goal yet is.
        stand_down_timeout [s]: while a team mate announces a victim it has in sight and is
            heading for, this robot stops ("standby") for up to this long -- the mission
            ends when the victim is reached, so driving on only adds path -- then resumes
            exploring (the finder may be unable to get there). 0 = never stand down.
        jump_distance [m]: pose jumps longer than this are not added to distance travelled.
        search_range [m]: the victim sensor's range (sar_sim's victim_sensor.range, 3 m):
            besides the laser frontiers, the edges of the area the victim sensor has covered
            from this close are candidates, and uncovered free cells add to U_I
            (`search_coverage`); 0 = plain occupancy frontiers, the dissertation's.
        search_weight [bits per cell]: U_I of a free cell the victim sensor has not covered
            (an unknown cell counts 1 bit): below 1, laser frontiers come first and pockets
            the victim sensor missed are looked into when near (measured in
            `search_coverage`).
        search_team_map: free cells known only from team mates' maps (the merged map) count
            as not covered too (default: they are the team mates' to search).
        team_search: cells team mates' victim sensors have covered count as covered here
            too, estimated from their announced positions (the free cells within search_range
            in line of sight on the decision map, `search_coverage.visible_polygon`, sampled
            along the segment between two announcements); every robot then announces its goal
            (or position) at least every team_announce_period. Without it a robot's own laser
            maps 6 m into a team mate's ground, and the part its own 3 m victim sensor has not
            covered counts as unsearched: it goes to search what the team mate searched.
        share_dead_ends: a spot a team mate stood at and left is blacklisted here as if this
            robot had reached it (blacklist_timeout): when a team mate's claim moves on
            (a new goal beyond goal_keep_radius, or none) while its announced position is
            within goal_keep_radius of the old claim, the frontier there, if still one, is one
            the mate could not resolve from as close as it got. Blacklists are each robot's
            own, so without it every robot in turn drives to a frontier that cannot be
            observed (issue 17: fig5_9_worlds seed 10, 54 of the team's 288 targets were a
            team mate's earlier ones, none of them reached before).
        observable_gain: U_I (eq. 4.9) counts only unknown cells a sensor on the free side
            could observe: within 2 x region_radius, stepping through unknown cells, of a
            known-free cell (`information_gain.observable_unknown`). Eq. 4.9 sums every cell
            of R, so a frontier beside a mapped wall or block scores the never-observable
            unknown behind it (up to a third of R beside the field's outer wall).
        pocket_gain: U_I (eq. 4.9) of a frontier cell is at most the size of the unknown
            region it opens onto (`information_gain.opening_area`): a pocket enclosed by
            mapped cells, such as the shadow behind a rubble block, holds no more bits than
            its cells, while eq. 4.9's square R also counts the unknown around it. Pocket
            frontiers all along a robot's path drew its team mates after it (issue 17,
            `docs/results/bench_team/team_spread/`).
        mate_wake_radius [m]: frontiers near where a team mate has driven count as covered by
            it (`coordination.wake_coverage`: 1 on its path, falling linearly to 0 at this
            distance; its gain is cut by team_reduction x that share, eq. 4.8), its path
            known from its announced positions, filled in every 0.5 m between two at most
            this far apart; every robot then announces its goal (or position) at least every
            team_announce_period. Rubble leaves unknown pockets all along a robot's path,
            and their frontiers drew team mates after it: in `fig5_9_same_world` seed 20,
            59 % of the team's goals lay within 3 m of a team mate's path. The robot's own
            target (within goal_keep_radius of where it was chosen) is exempt: it is not
            dropped because a wake grew past it after it was chosen. 0 = off (the rule
            before issue 17 and the default until session 14; 3 m since: over 140 paired
            team missions of the bench it lowered redundant coverage 17 % -> 12 % at the
            same time to the victim, `docs/results/bench_team/wake_default/`). Acts through
            the team coverage, so on nearest frontier under "utility_reduction" (which has
            no team rule) only through the periodic announcements it makes.
        free_below, occupied_from: occupancy thresholds (sar_common.grid.trinary).
        coordination: how the team divides the work (`coordination`): "assignment" (greedy
            assignment of frontiers over path costs, Burgard et al. 2005) or
            "utility_reduction" (the dissertation's reduction around team mates' goals,
            with team_partition; the behaviour before coordination existed).
        contact_age [s]: with "assignment", team mates heard from within this are agents of
            the assignment (their path costs from their announced positions); older ones
            count by their last claim only.
        claim_memory [s]: with "assignment", a claim older than contact_age is weighted
            linearly down to 0 at this age (team mates are remembered this long).
        team_announce_period [s]: with "assignment" or team_search, the goal (or, with
            none, the position) is announced at least this often, so team mates know where
            this robot is.
        share_crowded: regions team mates' percolators found crowded (sent with their team
            goals) scale the gain like this robot's own crowded regions (percolator only).
        leave_own_side: while leaving (U_I alone), frontiers the team covers (near a team
            mate's goal, on its side of the partition, or assigned to it) are skipped when
            any other remains: choosing by gain alone, a leaving robot otherwise crosses into
            its team mates' regions, which a share of 0.5-0.9 less gain does not prevent.
        leave_score: how a leaving robot scores the frontiers at least leave_min_distance
            away: "gain" (U_I alone, ignoring the cost, as section 4.1.2 says) or "utility"
            (eq. 4.8's U_I - U_C, as when not leaving): choosing by gain alone sends the
            robot to the best void anywhere on the map, however far.
    """

    strategy: str = "percolator"
    cost_model: str = "wavefront"
    region_radius: float = 1.0
    min_frontier_extent: float = float("nan")
    weights: UtilityWeights = field(default_factory=UtilityWeights)
    cost: CostConfig = field(default_factory=CostConfig)
    percolator: PercolatorConfig = field(default_factory=PercolatorConfig)
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    team_goal_radius: float = 3.0
    goal_tolerance: float = 0.3
    frontier_reach: float = 0.5
    min_goal_gain: float = 5.0
    replan_period: float = 2.0
    idle_replan_period: float = 0.5
    switch_margin: float = 50.0
    goal_keep_radius: float = 1.5
    progress_timeout: float = 15.0
    progress_min: float = 0.3
    progress_region_radius: float = 0.0
    blacklist_radius: float = 0.5
    blacklist_timeout: float = 60.0
    blacklist_growth: float = 1.0
    max_recoveries: int = 2
    blocked_passage_memory: float = 0.0
    narrow_fallback: bool = True
    leave_hysteresis: float = 0.05
    leave_min_distance: float = 3.0
    crowded_radius: float = float("nan")
    crowded_memory: float = 120.0
    crowded_gain_factor: float = 0.25
    use_cluster_estimate: bool = False
    cluster_radius: float = 1.5
    cluster_weight: float = 0.5
    victim_approach_distance: float = 0.6
    victim_progress_timeout: float = 40.0
    victim_retry_after: float = 60.0
    trail_traversable: bool = True
    percolator_period: float = 0.5
    global_map_timeout: float = 30.0
    team_goal_timeout: float = 30.0
    stand_down_timeout: float = 60.0
    team_partition: bool = True
    partition_share: float = 0.5
    partition_by: str = "goal"
    jump_distance: float = 1.0
    search_range: float = 3.0
    search_weight: float = 0.3
    search_team_map: bool = False
    team_search: bool = False
    share_dead_ends: bool = False
    observable_gain: bool = False
    pocket_gain: bool = False
    mate_wake_radius: float = 3.0
    free_below: int = 25
    occupied_from: int = 65
    coordination: str = "utility_reduction"
    contact_age: float = 10.0
    claim_memory: float = 120.0
    team_announce_period: float = 2.0
    share_crowded: bool = True
    leave_own_side: bool = False
    leave_score: str = "gain"

    def __post_init__(self) -> None:
        for name, allowed in (("strategy", STRATEGIES), ("partition_by", PARTITION_SITES),
                              ("leave_score", LEAVE_SCORES),
                              ("coordination", COORDINATION_MODES),
                              ("cost_model", COST_MODELS)):
            if getattr(self, name) not in allowed:
                raise ExplorerError(f"{name} must be one of {allowed}, got "
                                    f"{getattr(self, name)!r}")
        for name in ("region_radius", "team_goal_radius", "goal_tolerance", "frontier_reach",
                     "replan_period", "idle_replan_period",
                     "progress_timeout", "blacklist_radius", "blacklist_timeout",
                     "leave_min_distance", "cluster_radius", "victim_approach_distance",
                     "global_map_timeout", "team_goal_timeout", "percolator_period",
                     "jump_distance", "min_goal_gain", "switch_margin", "goal_keep_radius",
                     "progress_min", "progress_region_radius", "leave_hysteresis",
                     "crowded_memory", "search_range",
                     "stand_down_timeout", "search_weight", "contact_age", "claim_memory",
                     "team_announce_period", "mate_wake_radius",
                     "victim_progress_timeout", "victim_retry_after",
                     "blocked_passage_memory"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ExplorerError(f"{name} must be finite and >= 0, got {v}")
        if not (np.isnan(self.crowded_radius) or self.crowded_radius >= 0):
            raise ExplorerError(f"crowded_radius must be >= 0 or NaN, got {self.crowded_radius}")
        if not (np.isfinite(self.blacklist_growth) and self.blacklist_growth >= 1.0):
            raise ExplorerError(f"blacklist_growth must be finite and >= 1, got "
                                f"{self.blacklist_growth}")
        if not 0.0 <= self.crowded_gain_factor <= 1.0:
            raise ExplorerError(f"crowded_gain_factor must be in [0, 1], got "
                                f"{self.crowded_gain_factor}")
        if not 0.0 <= self.partition_share <= 1.0:
            raise ExplorerError(f"partition_share must be in [0, 1], got {self.partition_share}")
        if not 0.0 <= self.cluster_weight <= 1.0:
            raise ExplorerError(f"cluster_weight must be in [0, 1], got {self.cluster_weight}")
        if not (0 <= self.free_below <= self.occupied_from <= 100):
            raise ExplorerError("need 0 <= free_below <= occupied_from <= 100")

    @property
    def crowded_extent(self) -> float:
        if np.isfinite(self.crowded_radius):
            return float(self.crowded_radius)
        return float(self.percolator.sensing_range)

    @property
    def frontier_extent(self) -> float:
        if np.isfinite(self.min_frontier_extent):
            return float(self.min_frontier_extent)
        return 2.0 * self.cost.lethal_radius


@dataclass(frozen=True)
class ExplorerStatusData:
    """What the node publishes on explore/status (see sar_interfaces/ExplorerStatus)."""

    state: str = IDLE
    strategy: str = "percolator"
    p_find: float = float("nan")
    utility: float = float("nan")
    goal: tuple[float, float] | None = None
    frontier_count: int = 0
    distance_travelled: float = 0.0
    using_global_map: bool = False
    follower_state: str = ""
    warnings: tuple[str, ...] = ()
    leave_events: int = 0


@dataclass(frozen=True)
class Decision:
    """Output of one `Explorer.step`.

    Attributes:
        command: velocity command (m/s, rad/s).
        status: the status.
        goal_changed: the goal differs from the previous step's.
        announce: send the goal to the team now (it changed, or the robot is heading for a
            victim and the last announcement is a third of team_goal_timeout old).
        victim_goal: the goal is a victim in sight (the TeamGoal's `victim` flag).
        path: (K, 2) waypoints being followed (m, own map frame).
        frontiers: list of (K, 2) frontier cell centres per group (m), for visualisation.
    """

    command: Command
    status: ExplorerStatusData
    goal_changed: bool = False
    announce: bool = False
    victim_goal: bool = False
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    frontiers: tuple[np.ndarray, ...] = ()
