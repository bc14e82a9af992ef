"""OpenSCENARIO test files written by the tests themselves: a Euro NCAP-style car-to-car rear base scenario
(parameters, derived ``${}`` parameters, catalogs, a straight OpenDRIVE road, a braking story switched by a
``ParameterCondition``, stop triggers on variables a catalog maneuver sets), distributions over it, an
X-intersection crossing, a Euro NCAP CPNA-style VRU crossing (a straight polyline synchronised to the ego), a CBNA-style
bicycle crossing at a junction (routes, route positions, parked cars on the side road), and a
CCFhol-style head-on swerve written the way Euro NCAP's own files write it."""

from __future__ import annotations

import re
from pathlib import Path

XODR = """<?xml version="1.0" encoding="utf-8"?>
<OpenDRIVE>
  <header revMajor="1" revMinor="6" name="straight"/>
  <road id="0" junction="-1" length="{length}">
    <type s="0" type="motorway"><speed max="130" unit="km/h"/></type>
    <planView><geometry s="0" x="0" y="0" hdg="0" length="{length}"><line/></geometry></planView>
    <lanes>
      <laneSection s="0">
        <left>
          <lane id="1" type="driving"><width sOffset="0" a="{width}" b="0" c="0" d="0"/></lane>
        </left>
        <center><lane id="0" type="none"/></center>
        <right>
          <lane id="-1" type="driving"><width sOffset="0" a="{width}" b="0" c="0" d="0"/></lane>
          <lane id="-2" type="driving"><width sOffset="0" a="{width}" b="0" c="0" d="0"/></lane>
          <lane id="-3" type="border"><width sOffset="0" a="0.5" b="0" c="0" d="0"/></lane>
        </right>
      </laneSection>
    </lanes>
  </road>
</OpenDRIVE>
"""

VEHICLES = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="vehicles"/>
  <Catalog name="Vehicles">
    <Vehicle name="TestCar" vehicleCategory="car">
      <ParameterDeclarations>
        <ParameterDeclaration name="Length" parameterType="double" value="4.5"/>
      </ParameterDeclarations>
      <BoundingBox><Center x="1.3" y="0" z="0.75"/><Dimensions length="$Length" width="1.8" height="1.5"/></BoundingBox>
      <Performance maxSpeed="70" maxAcceleration="5" maxDeceleration="10"/>
      <Axles>
        <FrontAxle maxSteering="0.5" wheelDiameter="0.6" trackWidth="1.5" positionX="2.7" positionZ="0.3"/>
        <RearAxle maxSteering="0" wheelDiameter="0.6" trackWidth="1.5" positionX="0" positionZ="0.3"/>
      </Axles>
      <Properties/>
    </Vehicle>
  </Catalog>
</OpenSCENARIO>
"""

MANEUVERS = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="maneuvers"/>
  <Catalog name="ManeuverCatalog">
    <Maneuver name="FlagCollision">
      <ParameterDeclarations>
        <ParameterDeclaration name="other" parameterType="string" value="Target"/>
      </ParameterDeclarations>
      <Event name="AtCollision" priority="parallel" maximumExecutionCount="1">
        <Action name="SetFlag">
          <GlobalAction><VariableAction variableRef="collided"><SetAction value="true"/></VariableAction></GlobalAction>
        </Action>
        <StartTrigger><ConditionGroup><Condition name="hit" delay="0" conditionEdge="none">
          <ByEntityCondition>
            <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
            <EntityCondition><CollisionCondition><EntityRef entityRef="$other"/></CollisionCondition></EntityCondition>
          </ByEntityCondition>
        </Condition></ConditionGroup></StartTrigger>
      </Event>
    </Maneuver>
  </Catalog>
</OpenSCENARIO>
"""

ENVIRONMENTS = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="environments"/>
  <Catalog name="Environments">
    <Environment name="Day">
      <TimeOfDay animation="false" dateTime="2026-06-21T12:00:00"/>
      <Weather fractionalCloudCover="zeroOktas"><Sun elevation="${65*pi/180}" azimuth="0" illuminance="100000"/></Weather>
      <RoadCondition frictionScaleFactor="1.0"/>
    </Environment>
    <Environment name="WetNight">
      <Weather><Sun elevation="0" azimuth="0" illuminance="0.1"/><Precipitation precipitationType="rain" precipitationIntensity="5"/></Weather>
      <RoadCondition frictionScaleFactor="0.6"/>
    </Environment>
  </Catalog>
</OpenSCENARIO>
"""

CCR = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CCR base scenario (test)"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Ego_speed_kph" parameterType="double" value="50"/>
    <ParameterDeclaration name="Target_speed_kph" parameterType="double" value="0"/>
    <ParameterDeclaration name="Headway_s" parameterType="double" value="4">
      <ConstraintGroup><ValueConstraint rule="greaterOrEqual" value="2"/></ConstraintGroup>
    </ParameterDeclaration>
    <ParameterDeclaration name="Offset_m" parameterType="double" value="0"/>
    <ParameterDeclaration name="isBraking" parameterType="boolean" value="false"/>
    <ParameterDeclaration name="Gap_m" parameterType="double" value="12"/>
    <ParameterDeclaration name="Decel" parameterType="double" value="6"/>
    <ParameterDeclaration name="Brake_delay_s" parameterType="double" value="1"/>
    <ParameterDeclaration name="Scenario_ID" parameterType="string" value="CCRs"/>
    <ParameterDeclaration name="Environment" parameterType="string" value="Day"/>
    <ParameterDeclaration name="_ego_ms" parameterType="double" value="${$Ego_speed_kph/3.6}"/>
    <ParameterDeclaration name="_target_ms" parameterType="double" value="${$Target_speed_kph / 3.6}"/>
  </ParameterDeclarations>
  <VariableDeclarations>
    <VariableDeclaration name="collided" variableType="boolean" value="false"/>
  </VariableDeclarations>
  <CatalogLocations>
    <VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog>
    <ManeuverCatalog><Directory path="catalogs/maneuvers"/></ManeuverCatalog>
    <EnvironmentCatalog><Directory path="catalogs/environments"/></EnvironmentCatalog>
  </CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/straight.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="Target">
      <CatalogReference catalogName="Vehicles" entryName="TestCar">
        <ParameterAssignments><ParameterAssignment parameterRef="Length" value="4.5"/></ParameterAssignments>
      </CatalogReference>
    </ScenarioObject>
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <GlobalAction><EnvironmentAction><CatalogReference catalogName="Environments" entryName="$Environment"/></EnvironmentAction></GlobalAction>
        <Private entityRef="Ego">
          <PrivateAction><TeleportAction><Position><LanePosition roadId="0" laneId="-1" s="{ego_s}"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="$_ego_ms"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
        <Private entityRef="Target">
          <PrivateAction><TeleportAction><Position>
            <RelativeLanePosition entityRef="Ego" dLane="0" ds="${{$Headway_s * ($_ego_ms - $_target_ms) + 4.5}}" offset="$Offset_m"/>
          </Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="$_target_ms"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
      </Actions>
    </Init>
    <Story name="Flags">
      <Act name="Flags">
        <ManeuverGroup name="Flags" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"/>
          <CatalogReference catalogName="ManeuverCatalog" entryName="FlagCollision">
            <ParameterAssignments><ParameterAssignment parameterRef="other" value="Target"/></ParameterAssignments>
          </CatalogReference>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none">
          <ByValueCondition><SimulationTimeCondition value="0" rule="greaterThan"/></ByValueCondition>
        </Condition></ConditionGroup></StartTrigger>
      </Act>
    </Story>
    <Story name="Braking">
      <Act name="PlaceAndBrake">
        <ManeuverGroup name="TargetGroup" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Target"/></Actors>
          <Maneuver name="Place">
            <Event name="PlaceEvent" priority="override">
              <Action name="PlaceAction"><PrivateAction><LongitudinalAction>
                <LongitudinalDistanceAction entityRef="Ego" distance="$Gap_m" freespace="true" continuous="false"
                  displacement="leadingReferencedEntity" coordinateSystem="entity"/>
              </LongitudinalAction></PrivateAction></Action>
            </Event>
          </Maneuver>
          <Maneuver name="Brake">
            <Event name="BrakeEvent" priority="override">
              <Action name="BrakeAction"><PrivateAction><LongitudinalAction><SpeedAction>
                <SpeedActionDynamics dynamicsShape="linear" value="$Decel" dynamicsDimension="rate"/>
                <SpeedActionTarget><AbsoluteTargetSpeed value="0"/></SpeedActionTarget>
              </SpeedAction></LongitudinalAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="after" delay="$Brake_delay_s" conditionEdge="none">
                <ByValueCondition><StoryboardElementStateCondition storyboardElementType="maneuver"
                  storyboardElementRef="Place" state="completeState"/></ByValueCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
          </Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="isCCRb" delay="0" conditionEdge="none">
          <ByValueCondition><ParameterCondition parameterRef="isBraking" rule="equalTo" value="true"/></ByValueCondition>
        </Condition></ConditionGroup></StartTrigger>
      </Act>
    </Story>
    <StopTrigger>
      <ConditionGroup><Condition name="hit" delay="1" conditionEdge="none">
        <ByValueCondition><VariableCondition variableRef="collided" rule="equalTo" value="true"/></ByValueCondition>
      </Condition></ConditionGroup>
      <ConditionGroup><Condition name="stopped" delay="1" conditionEdge="none">
        <ByEntityCondition>
          <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
          <EntityCondition><StandStillCondition duration="0.1"/></EntityCondition>
        </ByEntityCondition>
      </Condition></ConditionGroup>
      <ConditionGroup><Condition name="time" delay="0" conditionEdge="none">
        <ByValueCondition><SimulationTimeCondition value="{stop_s}" rule="greaterThan"/></ByValueCondition>
      </Condition></ConditionGroup>
    </StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def distribution(scenario_file: str, factors: dict[str, list[str]], multi: list[dict[str, str]] | None = None) -> str:
    """A deterministic ParameterValueDistribution over ``scenario_file`` (one set per factor, plus value sets)."""
    parts = []
    for name, values in factors.items():
        elements = "".join(f'<Element value="{v}"/>' for v in values)
        parts.append(f'<DeterministicSingleParameterDistribution parameterName="{name}">'
                     f"<DistributionSet>{elements}</DistributionSet></DeterministicSingleParameterDistribution>")
    if multi:
        sets = "".join("<ParameterValueSet>" + "".join(f'<ParameterAssignment parameterRef="{k}" value="{v}"/>'
                                                        for k, v in s.items()) + "</ParameterValueSet>" for s in multi)
        parts.append("<DeterministicMultiParameterDistribution><ValueSetDistribution>" + sets +
                     "</ValueSetDistribution></DeterministicMultiParameterDistribution>")
    return ('<?xml version="1.0" encoding="utf-8"?>\n<OpenSCENARIO>\n'
            '  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="variations"/>\n'
            f'  <ParameterValueDistribution><ScenarioFile filepath="{scenario_file}"/>'
            f"<Deterministic>{''.join(parts)}</Deterministic></ParameterValueDistribution>\n</OpenSCENARIO>\n")


def write_tree(root: Path, *, ego_s: float = 100.0, stop_s: float = 10.0, lane_width_m: float = 3.5,
               length_m: float = 1500.0, ccr: str | None = None) -> Path:
    """Write the base scenario, its catalogs and its road under ``root``; returns the scenario file."""
    (root / "catalogs" / "vehicles").mkdir(parents=True, exist_ok=True)
    (root / "catalogs" / "maneuvers").mkdir(parents=True, exist_ok=True)
    (root / "catalogs" / "environments").mkdir(parents=True, exist_ok=True)
    (root / "roads").mkdir(exist_ok=True)
    (root / "catalogs" / "vehicles" / "Vehicles.xosc").write_text(VEHICLES)
    (root / "catalogs" / "maneuvers" / "Maneuvers.xosc").write_text(MANEUVERS)
    (root / "catalogs" / "environments" / "Environments.xosc").write_text(ENVIRONMENTS)
    (root / "roads" / "straight.xodr").write_text(XODR.format(length=length_m, width=lane_width_m))
    path = root / "ccr.xosc"
    path.write_text((ccr or CCR).replace("{ego_s}", str(ego_s)).replace("{stop_s}", str(stop_s))
                    .replace("${{", "${").replace("}}\"", "}\""))
    return path


CUT_IN = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="cut-in (test)"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Ego_speed" parameterType="double" value="25"/>
    <ParameterDeclaration name="LaneChange_s" parameterType="double" value="2"/>
  </ParameterDeclarations>
  <CatalogLocations><VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog></CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/straight.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="Cutter"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="Lead"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <Private entityRef="ego">
          <PrivateAction><TeleportAction><Position><RoadPosition roadId="0" s="200" t="-1.75"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="$Ego_speed"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
        <Private entityRef="Cutter">
          <PrivateAction><TeleportAction><Position><RelativeObjectPosition entityRef="ego" dx="30" dy="-3.5"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><RelativeTargetSpeed entityRef="ego" value="-5" speedTargetValueType="delta" continuous="false"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
        <Private entityRef="Lead">
          <PrivateAction><TeleportAction><Position><LanePosition roadId="0" laneId="-1" s="300" offset="0.5"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="20"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
      </Actions>
    </Init>
    <Story name="S">
      <Act name="A">
        <ManeuverGroup name="CutterGroup" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Cutter"/></Actors>
          <Maneuver name="CutIn">
            <Event name="Blink" priority="parallel">
              <Action name="BlinkOn"><PrivateAction><AppearanceAction><LightStateAction transitionTime="0">
                <LightType><VehicleLight vehicleLightType="indicatorLeft"/></LightType><LightState mode="flashing"/>
              </LightStateAction></AppearanceAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="t1" delay="0" conditionEdge="rising">
                <ByValueCondition><SimulationTimeCondition value="1" rule="greaterThan"/></ByValueCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
            <Event name="Change" priority="parallel">
              <Action name="ChangeAction"><PrivateAction><LateralAction><LaneChangeAction>
                <LaneChangeActionDynamics dynamicsShape="sinusoidal" value="$LaneChange_s" dynamicsDimension="time"/>
                <LaneChangeTarget><RelativeTargetLane entityRef="Cutter" value="1"/></LaneChangeTarget>
              </LaneChangeAction></LateralAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="after" delay="0.5" conditionEdge="none">
                <ByValueCondition><StoryboardElementStateCondition storyboardElementType="event" storyboardElementRef="Blink" state="endTransition"/></ByValueCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
            <Event name="BlinkOff" priority="parallel">
              <Action name="BlinkOffAction"><PrivateAction><AppearanceAction><LightStateAction>
                <LightType><VehicleLight vehicleLightType="indicatorLeft"/></LightType><LightState mode="off"/>
              </LightStateAction></AppearanceAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="done" delay="0" conditionEdge="none">
                <ByValueCondition><StoryboardElementStateCondition storyboardElementType="action" storyboardElementRef="ChangeAction" state="completeState"/></ByValueCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
            <Event name="Go" priority="parallel">
              <Action name="GoAction"><PrivateAction><LongitudinalAction><SpeedAction>
                <SpeedActionDynamics dynamicsShape="linear" value="50" dynamicsDimension="distance"/>
                <SpeedActionTarget><AbsoluteTargetSpeed value="10"/></SpeedActionTarget>
              </SpeedAction></LongitudinalAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="ttc" delay="0" conditionEdge="none">
                <ByEntityCondition>
                  <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Cutter"/></TriggeringEntities>
                  <EntityCondition><TimeToCollisionCondition value="1.5" rule="lessThan" freespace="true" coordinateSystem="entity"
                    relativeDistanceType="longitudinal"><TimeToCollisionConditionTarget><EntityRef entityRef="ego"/></TimeToCollisionConditionTarget>
                  </TimeToCollisionCondition></EntityCondition>
                </ByEntityCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
          </Maneuver>
        </ManeuverGroup>
        <ManeuverGroup name="LeadGroup" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Lead"/></Actors>
          <Maneuver name="LeadBrakes">
            <Event name="Brake" priority="parallel">
              <Action name="BrakeAction"><PrivateAction><LongitudinalAction><SpeedAction>
                <SpeedActionDynamics dynamicsShape="linear" value="4" dynamicsDimension="time"/>
                <SpeedActionTarget><AbsoluteTargetSpeed value="0"/></SpeedActionTarget>
              </SpeedAction></LongitudinalAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="close" delay="0" conditionEdge="none">
                <ByEntityCondition>
                  <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="ego"/></TriggeringEntities>
                  <EntityCondition><RelativeDistanceCondition entityRef="Lead" relativeDistanceType="longitudinal"
                    freespace="true" rule="lessThan" value="40" coordinateSystem="entity"/></EntityCondition>
                </ByEntityCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
          </Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none">
          <ByValueCondition><SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition>
        </Condition></ConditionGroup></StartTrigger>
      </Act>
    </Story>
    <StopTrigger><ConditionGroup><Condition name="end" delay="0" conditionEdge="none">
      <ByValueCondition><SimulationTimeCondition value="12" rule="greaterThan"/></ByValueCondition>
    </Condition></ConditionGroup></StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def _arm(rid: str, x: float, y: float, hdg: float, link: str) -> str:
    lanes = ('<lanes><laneSection s="0"><left><lane id="1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" '
             'd="0"/></lane></left><center><lane id="0" type="none"/></center><right><lane id="-1" type="driving">'
             '<width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane></right></laneSection></lanes>')
    return (f'<road id="{rid}" junction="-1" length="150"><link><{link} elementType="junction" elementId="100"/></link>'
            f'<type s="0" type="town"><speed max="60" unit="km/h"/></type><planView><geometry s="0" x="{x}" y="{y}" '
            f'hdg="{hdg}" length="150"><line/></geometry></planView>{lanes}</road>')


XING_XODR = ('<?xml version="1.0" encoding="utf-8"?>\n<OpenDRIVE><header revMajor="1" revMinor="6" name="x"/>'
             + _arm("1", 0, -160, 1.5707963267948966, "successor")    # south: the ego's approach
             + _arm("2", -160, 0, 0, "successor")                    # west: left of the ego
             + _arm("3", 0, 160, -1.5707963267948966, "successor")   # north: oncoming
             + _arm("4", 10, 0, 0, "predecessor")                    # east: right, drawn away from the junction
             + '<road id="10" junction="100" length="20"><planView><geometry s="0" x="1.75" y="-10" hdg="1.57" '
               'length="20"><line/></geometry></planView><lanes><laneSection s="0"><center><lane id="0" '
               'type="none"/></center><right><lane id="-1" type="driving"><width sOffset="0" a="3.5" b="0" c="0" '
               'd="0"/></lane></right></laneSection></lanes></road>'
             + '<junction id="100" name="x"><connection id="0" incomingRoad="1" connectingRoad="10" '
               'contactPoint="start"/></junction></OpenDRIVE>\n')

CROSSING = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CCCscp-like crossing"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Ego_kph" parameterType="double" value="50"/>
    <ParameterDeclaration name="Ego_distance" parameterType="double" value="60"/>
    <ParameterDeclaration name="Target_kph" parameterType="double" value="30"/>
    <ParameterDeclaration name="Target_distance" parameterType="double" value="36"/>
    <ParameterDeclaration name="Target_road" parameterType="string" value="2"/>
    <ParameterDeclaration name="Target_lane" parameterType="int" value="-1"/>
    <ParameterDeclaration name="Target_s" parameterType="double" value="${160 - 3.55 - $Target_distance}"/>
    <ParameterDeclaration name="Ego_exit" parameterType="string" value="3"/>
    <ParameterDeclaration name="Start_time" parameterType="double" value="-1"/>
    <ParameterDeclaration name="Start_kph" parameterType="double" value="30"/>
  </ParameterDeclarations>
  <CatalogLocations><VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog></CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/x.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="Target"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <Private entityRef="Ego">
          <PrivateAction><TeleportAction><Position><LanePosition roadId="1" laneId="-1" s="${160 - 3.55 - $Ego_distance}"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="${$Ego_kph / 3.6}"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
          <PrivateAction><RoutingAction><AssignRouteAction><Route name="r" closed="false">
            <Waypoint routeStrategy="shortest"><Position><LanePosition roadId="1" laneId="-1" s="0"/></Position></Waypoint>
            <Waypoint routeStrategy="shortest"><Position><RoadPosition roadId="$Ego_exit" s="50" t="0"/></Position></Waypoint>
          </Route></AssignRouteAction></RoutingAction></PrivateAction>
        </Private>
        <Private entityRef="Target">
          <PrivateAction><TeleportAction><Position><LanePosition roadId="$Target_road" laneId="$Target_lane" s="$Target_s"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="${$Target_kph / 3.6}"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
      </Actions>
    </Init>
    <Story name="S">
      <Act name="A">
        <ManeuverGroup name="G" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Target"/></Actors>
          <Maneuver name="M">
            <Event name="SetOff" priority="override">
              <Action name="Go"><PrivateAction><LongitudinalAction><SpeedAction>
                <SpeedActionDynamics dynamicsShape="linear" value="3" dynamicsDimension="rate"/>
                <SpeedActionTarget><AbsoluteTargetSpeed value="${$Start_kph / 3.6}"/></SpeedActionTarget>
              </SpeedAction></LongitudinalAction></PrivateAction></Action>
              <StartTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none">
                <ByValueCondition><SimulationTimeCondition value="$Start_time" rule="greaterThan"/></ByValueCondition>
              </Condition></ConditionGroup></StartTrigger>
            </Event>
          </Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="s" delay="0" conditionEdge="none">
          <ByValueCondition><ParameterCondition parameterRef="Start_time" rule="greaterOrEqual" value="0"/></ByValueCondition>
        </Condition></ConditionGroup></StartTrigger>
      </Act>
    </Story>
    <StopTrigger><ConditionGroup><Condition name="end" delay="0" conditionEdge="none">
      <ByValueCondition><SimulationTimeCondition value="8" rule="greaterThan"/></ByValueCondition>
    </Condition></ConditionGroup></StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def write_crossing(root: Path) -> Path:
    """Write the crossing scenario, its X-intersection and the vehicle catalog under ``root``."""
    write_tree(root)
    (root / "roads" / "x.xodr").write_text(XING_XODR)
    path = root / "crossing.xosc"
    path.write_text(CROSSING)
    return path


def synced_crossing(master: str, target: str, final_speed: str = '<AbsoluteSpeed value="${$Target_kph / 3.6}"/>',
                    set_off: bool = False, vertices: tuple[str, ...] = ()) -> str:
    """:data:`CROSSING` with the target synchronised to the ego from the start, as Euro NCAP's CCCscp files time
    their targets: it reaches ``target`` (a position element) when the ego's reference point reaches ``master``, at
    ``final_speed`` (a FinalSpeed child); ``set_off`` keeps the target's SpeedAction beside it; ``vertices``
    (position elements) add a FollowTrajectoryAction polyline through them."""
    sync = ('<Action name="Sync"><PrivateAction><SynchronizeAction masterEntityRef="Ego">'
            f'<TargetPositionMaster>{master}</TargetPositionMaster><TargetPosition>{target}</TargetPosition>'
            f'<FinalSpeed>{final_speed}</FinalSpeed></SynchronizeAction></PrivateAction></Action>')
    if vertices:
        points = "".join(f"<Vertex><Position>{v}</Position></Vertex>" for v in vertices)
        sync += ('<Action name="Path"><PrivateAction><RoutingAction><FollowTrajectoryAction>'
                 f'<Trajectory name="across" closed="false"><Shape><Polyline>{points}</Polyline></Shape></Trajectory>'
                 '<TimeReference><None/></TimeReference><TrajectoryFollowingMode followingMode="position"/>'
                 '</FollowTrajectoryAction></RoutingAction></PrivateAction></Action>')
    text = CROSSING.replace('<Action name="Go">', sync + '<Action name="Go">')
    if not set_off:
        text = re.sub(r'<Action name="Go">.*?</Action>', "", text, flags=re.S)
    return text.replace('name="Start_time" parameterType="double" value="-1"',
                        'name="Start_time" parameterType="double" value="0"')


# ------------------------------------------------------------------------------------------ VRU crossings

CPNA = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CPNA base scenario (test)"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Ego_speed_kph" parameterType="double" value="40"/>
    <ParameterDeclaration name="VRU_speed_kph" parameterType="double" value="5"/>
    <ParameterDeclaration name="Impact_t" parameterType="double" value="-1.75"/>
    <ParameterDeclaration name="Cross_s" parameterType="double" value="160"/>
    <ParameterDeclaration name="VRU_start_t" parameterType="double" value="-5.75"/>
    <ParameterDeclaration name="VRU_end_t" parameterType="double" value="6"/>
    <ParameterDeclaration name="VRU_heading" parameterType="double" value="1.5707963267948966"/>
    <ParameterDeclaration name="Sync_time_s" parameterType="double" value="4"/>
    <ParameterDeclaration name="Scenario_ID" parameterType="string" value="CPNA"/>
    <ParameterDeclaration name="_ego_ms" parameterType="double" value="${$Ego_speed_kph / 3.6}"/>
    <ParameterDeclaration name="_ego_s" parameterType="double" value="100"/>
    <ParameterDeclaration name="_master_s" parameterType="double" value="${$_ego_s + $Sync_time_s * $_ego_ms}"/>
    <ParameterDeclaration name="_cross_s" parameterType="double" value="${$_master_s + 1.3 + 2.25 + 0.25}"/>
  </ParameterDeclarations>
  <CatalogLocations>
    <VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog>
  </CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/straight.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="VRU">
      <Pedestrian name="EPTa" mass="75" pedestrianCategory="pedestrian">
        <BoundingBox><Center x="0" y="0" z="0.9"/><Dimensions width="0.5" length="0.32" height="1.8"/></BoundingBox>
        <Properties/>
      </Pedestrian>
    </ScenarioObject>
    <!--OBSTRUCTION_ENTITY-->
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <Private entityRef="Ego">
          <PrivateAction><TeleportAction><Position><LanePosition roadId="0" laneId="-1" s="$_ego_s" offset="0"/></Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="$_ego_ms"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
        <Private entityRef="VRU">
          <PrivateAction><TeleportAction><Position>
            <WorldPosition x="$_cross_s" y="$VRU_start_t" z="0" h="$VRU_heading"/>
          </Position></TeleportAction></PrivateAction>
        </Private>
        <!--OBSTRUCTION_INIT-->
      </Actions>
    </Init>
    <Story name="VRUStory">
      <Act name="VRUAct">
        <ManeuverGroup name="VRUGroup" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="VRU"/></Actors>
          <Maneuver name="VRUManeuver">
            <Event name="VRUMove" priority="override">
              <Action name="VRUTrajectory"><PrivateAction><RoutingAction><FollowTrajectoryAction>
                <Trajectory name="VRUPath" closed="false">
                  <Shape><!--SHAPE--><Polyline>
                    <Vertex><Position><WorldPosition x="$_cross_s" y="$VRU_start_t" z="0" h="$VRU_heading"/></Position></Vertex>
                    <!--VERTEX-->
                    <Vertex><Position><WorldPosition x="$_cross_s" y="$VRU_end_t" z="0" h="$VRU_heading"/></Position></Vertex>
                  </Polyline></Shape>
                </Trajectory>
                <TimeReference><None/></TimeReference>
                <TrajectoryFollowingMode followingMode="position"/>
              </FollowTrajectoryAction></RoutingAction></PrivateAction></Action>
              <Action name="VRUSync"><PrivateAction>
                <SynchronizeAction masterEntityRef="Ego">
                  <TargetPositionMaster><LanePosition roadId="0" laneId="-1" s="$_master_s" offset="0"/></TargetPositionMaster>
                  <TargetPosition><WorldPosition x="$_cross_s" y="$Impact_t" z="0" h="$VRU_heading"/></TargetPosition>
                  <FinalSpeed><AbsoluteSpeed value="${$VRU_speed_kph / 3.6}"/></FinalSpeed>
                </SynchronizeAction>
              </PrivateAction></Action>
            </Event>
          </Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none">
          <ByValueCondition><SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition>
        </Condition></ConditionGroup></StartTrigger>
      </Act>
    </Story>
    <StopTrigger>
      <ConditionGroup><Condition name="hit" delay="0" conditionEdge="rising">
        <ByEntityCondition>
          <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
          <EntityCondition><CollisionCondition><EntityRef entityRef="VRU"/></CollisionCondition></EntityCondition>
        </ByEntityCondition>
      </Condition></ConditionGroup>
      <ConditionGroup><Condition name="time" delay="0" conditionEdge="none">
        <ByValueCondition><SimulationTimeCondition value="8" rule="greaterThan"/></ByValueCondition>
      </Condition></ConditionGroup>
    </StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""
"""A Euro NCAP CPNA-style file: an adult pedestrian standing on the nearside walks straight across (a two-vertex
polyline, heading +90° in the road frame) and is synchronised to the ego: it reaches ``TargetPosition`` (its
impact location) when the ego's reference point (the rear axle, 1.3 m behind the box centre of the 4.5 m car)
reaches ``TargetPositionMaster``, which is set so that the ego's front then touches the walker's near face
(0.25 m = half its 0.5 m shoulder width, which lies along the road while it crosses at 90°). The ego drives lane -1 (centre t = -1.75 m)."""

PARKED_ENTITY = """<ScenarioObject name="{name}"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>"""
PARKED_INIT = """<Private entityRef="{name}"><PrivateAction><TeleportAction><Position>
            <WorldPosition x="{x}" y="{y}" z="0" h="0"/></Position></TeleportAction></PrivateAction></Private>"""


def write_cpna(root: Path, *, params: dict[str, float] | None = None, parked: tuple[tuple[float, float], ...] = (),
               shape: str = "", vertex: str = "", text: str | None = None) -> Path:
    """Write a CPNA-style file (:data:`CPNA`) with its catalog and road under ``root``; ``params`` override the
    parameter defaults, ``parked`` adds parked cars (reference point x, y), ``shape`` / ``vertex`` insert a shape
    element before the polyline or a vertex inside it. Returns the scenario file."""
    write_tree(root)
    body = text or CPNA
    for name, value in (params or {}).items():
        body, n = re.subn(rf'(name="{name}" parameterType="double" value=")[^"]*"', rf'\g<1>{value}"', body)
        assert n == 1, name
    entities = "".join(PARKED_ENTITY.format(name=f"Parked{k}") for k in range(len(parked)))
    inits = "".join(PARKED_INIT.format(name=f"Parked{k}", x=x, y=y) for k, (x, y) in enumerate(parked))
    body = (body.replace("<!--OBSTRUCTION_ENTITY-->", entities).replace("<!--OBSTRUCTION_INIT-->", inits)
            .replace("<!--SHAPE-->", shape).replace("<!--VERTEX-->", vertex))
    path = root / "cpna.xosc"
    path.write_text(body)
    return path


# Euro NCAP CCFhol as their files write it: the target starts in the lane of the other direction heading against
# the road (a LanePosition of the ego's lane offset 3.5 m to the left, h = pi), a second oncoming car keeps 20 m
# freespace behind it (an Init LongitudinalDistanceAction, continuous), the target is synchronised to reach its
# swerve point when the ego reaches its own, then swerves into the ego's lane on clothoids.
CCFHOL = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CCFhol-like (test)"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="v" parameterType="double" value="${70 / 3.6}"/>
    <ParameterDeclaration name="Kappa" parameterType="double" value="0.004"/>
    <ParameterDeclaration name="Gvt_s" parameterType="double" value="END_S"/>
    <ParameterDeclaration name="Ego_sync_s" parameterType="double" value="${100 + 6 * $v}"/>
    <ParameterDeclaration name="Gvt_sync_s" parameterType="double" value="${$Ego_sync_s + 200}"/>
  </ParameterDeclarations>
  <CatalogLocations><VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog></CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/straight.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="GVT"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="SOV"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
  </Entities>
  <Storyboard>
    <Init><Actions>
      <Private entityRef="Ego">
        <PrivateAction><TeleportAction><Position><LanePosition roadId="0" laneId="-1" s="100"/>
          </Position></TeleportAction></PrivateAction>
        <PrivateAction><LongitudinalAction><SpeedAction>
          <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
          <SpeedActionTarget><AbsoluteTargetSpeed value="$v"/></SpeedActionTarget></SpeedAction>
            </LongitudinalAction></PrivateAction>
      </Private>
      <Private entityRef="GVT">
        <PrivateAction><TeleportAction><Position><LanePosition roadId="0" laneId="-1" s="$Gvt_s" offset="3.5">
          <Orientation h="${pi}"/></LanePosition></Position></TeleportAction></PrivateAction>
        <PrivateAction><LongitudinalAction><SpeedAction>
          <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
          <SpeedActionTarget><AbsoluteTargetSpeed value="$v"/></SpeedActionTarget></SpeedAction>
            </LongitudinalAction></PrivateAction>
      </Private>
      <Private entityRef="SOV">
        <PrivateAction><TeleportAction><Position><RelativeObjectPosition entityRef="GVT" dx="20" dy="0"/>
          </Position></TeleportAction></PrivateAction>
        <PrivateAction><LongitudinalAction><LongitudinalDistanceAction entityRef="GVT" distance="20" freespace="true"
          continuous="true" displacement="leadingReferencedEntity" coordinateSystem="road"/>
            </LongitudinalAction></PrivateAction>
      </Private>
    </Actions></Init>
    <Story name="S"><Act name="A">
      <ManeuverGroup name="G" maximumExecutionCount="1">
        <Actors selectTriggeringEntities="false"><EntityRef entityRef="GVT"/></Actors>
        <Maneuver name="Sync"><Event name="Sync" priority="override"><Action name="Sync"><PrivateAction>
          <SynchronizeAction masterEntityRef="Ego">
            <TargetPositionMaster><LanePosition roadId="0" laneId="-1" s="$Ego_sync_s"/></TargetPositionMaster>
            <TargetPosition><LanePosition roadId="0" laneId="1" s="$Gvt_sync_s"><Orientation h="${pi}"/>
              </LanePosition></TargetPosition>
            <FinalSpeed><AbsoluteSpeed value="$v"><TargetTimeSteadyState time="3"/></AbsoluteSpeed></FinalSpeed>
          </SynchronizeAction></PrivateAction></Action></Event></Maneuver>
        <Maneuver name="Swerve"><Event name="Swerve" priority="override">
          <Action name="Swerve"><PrivateAction><RoutingAction><FollowTrajectoryAction>
            <Trajectory name="S" closed="false"><Shape><ClothoidSpline>
              <ClothoidSplineSegment curvatureStart="$Kappa" curvatureEnd="$Kappa" length="24"/>
              <ClothoidSplineSegment curvatureStart="0" curvatureEnd="0" length="12"/>
              <ClothoidSplineSegment curvatureStart="${-$Kappa}" curvatureEnd="${-$Kappa}" length="24"/>
              <ClothoidSplineSegment curvatureStart="0" curvatureEnd="0" length="100"/>
            </ClothoidSpline></Shape></Trajectory>
            <TimeReference><None/></TimeReference><TrajectoryFollowingMode followingMode="position"/>
          </FollowTrajectoryAction></RoutingAction></PrivateAction></Action>
          <StartTrigger><ConditionGroup><Condition name="synced" delay="0" conditionEdge="none"><ByValueCondition>
            <StoryboardElementStateCondition storyboardElementType="maneuver" storyboardElementRef="Sync" state="completeState"/>
          </ByValueCondition></Condition></ConditionGroup></StartTrigger>
        </Event></Maneuver>
      </ManeuverGroup>
      <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none">
        <ByValueCondition><SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition>
      </Condition></ConditionGroup></StartTrigger>
    </Act></Story>
    <StopTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none">
      <ByValueCondition><SimulationTimeCondition value="20" rule="greaterThan"/></ByValueCondition>
    </Condition></ConditionGroup></StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def write_ccfhol(root: Path, kappa: float = 0.004, late_s: float = 0.2) -> Path:
    """The CCFhol-like file: the target's start puts it ``late_s`` behind its synchronisation at its speed."""
    v = 70 / 3.6
    ego_sync = 100 + 6 * v
    end_s = ego_sync + 200 + v * (6 + late_s)
    path = write_tree(root)
    path.write_text(CCFHOL.replace("END_S", f"{end_s:.6f}").replace('name="Kappa" parameterType="double" value="0.004"',
                                                                      f'name="Kappa" parameterType="double" value="{kappa}"'))
    return path


# --------------------------------------------------------------------------- a bicycle crossing at a junction

CBNA = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CBNA-like junction"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Ego_distance" parameterType="double" value="60"/>
    <ParameterDeclaration name="Parked_gap" parameterType="double" value="12"/>
    <ParameterDeclaration name="Stop_travel" parameterType="double" value="26"/>
  </ParameterDeclarations>
  <CatalogLocations><VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog></CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/x.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="VRU"><Vehicle name="bike" vehicleCategory="bicycle"><BoundingBox><Center x="0" y="0" z="0.9"/>
      <Dimensions width="0.6" length="1.9" height="1.8"/></BoundingBox>
      <Performance maxSpeed="10" maxAcceleration="3" maxDeceleration="6"/><Axles>
      <FrontAxle maxSteering="0.5" wheelDiameter="0.7" trackWidth="0.1" positionX="0.6" positionZ="0.35"/>
      <RearAxle maxSteering="0" wheelDiameter="0.7" trackWidth="0.1" positionX="-0.6" positionZ="0.35"/></Axles>
      <Properties/></Vehicle></ScenarioObject>
    <ScenarioObject name="ParkedLarge"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="ParkedSmall"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <Private entityRef="Ego">
          <PrivateAction><TeleportAction><Position>EGO_ROUTE_POS</Position></TeleportAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="${30 / 3.6}"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
          <PrivateAction><RoutingAction><AssignRouteAction>EGO_ROUTE</AssignRouteAction></RoutingAction></PrivateAction>
        </Private>
        <Private entityRef="VRU">
          <PrivateAction><TeleportAction><Position><RoutePosition><RouteRef>VRU_ROUTE</RouteRef><InRoutePosition>
            <FromLaneCoordinates laneId="-1" pathS="${158.25 - 20}" laneOffset="0"/></InRoutePosition></RoutePosition>
          </Position></TeleportAction></PrivateAction>
          <PrivateAction><RoutingAction><AssignRouteAction>VRU_ROUTE</AssignRouteAction></RoutingAction></PrivateAction>
        </Private>
        <Private entityRef="ParkedLarge">
          <PrivateAction><TeleportAction><Position><RoutePosition><RouteRef>FAR_ROUTE</RouteRef><InRoutePosition>
            <FromLaneCoordinates laneId="-1" pathS="${160 + 1.75 + $Parked_gap + 0.95}"/></InRoutePosition></RoutePosition>
          </Position></TeleportAction></PrivateAction>
        </Private>
        <Private entityRef="ParkedSmall">
          <PrivateAction><TeleportAction><Position>
            <RelativeObjectPosition entityRef="ParkedLarge" dx="${4.5 + 0.2}" dy="0"/>
          </Position></TeleportAction></PrivateAction>
        </Private>
      </Actions>
    </Init>
    <Story name="S"><Act name="A">
      <ManeuverGroup name="G" maximumExecutionCount="1">
        <Actors selectTriggeringEntities="false"><EntityRef entityRef="VRU"/></Actors>
        <Maneuver name="M"><Event name="E" priority="override"><Action name="Sync"><PrivateAction>
          <SynchronizeAction masterEntityRef="Ego">
            <TargetPositionMaster><RoutePosition><RouteRef>EGO_ROUTE</RouteRef><InRoutePosition>
              <FromRoadCoordinates pathS="${160 + 1.75 - 0.3 - 3.55}" t="0"/></InRoutePosition></RoutePosition></TargetPositionMaster>
            <TargetPosition><RoutePosition><RouteRef>VRU_ROUTE</RouteRef><InRoutePosition>
              <FromRoadCoordinates pathS="158.25" t="0"/></InRoutePosition></RoutePosition></TargetPosition>
            <FinalSpeed><AbsoluteSpeed value="${15 / 3.6}"><TargetDistanceSteadyState distance="10"/></AbsoluteSpeed></FinalSpeed>
          </SynchronizeAction></PrivateAction></Action>
          <StartTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none">
            <ByValueCondition><SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition>
          </Condition></ConditionGroup></StartTrigger>
        </Event></Maneuver>
      </ManeuverGroup>
      <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none">
        <ByValueCondition><SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition>
      </Condition></ConditionGroup></StartTrigger>
    </Act></Story>
    <StopTrigger><ConditionGroup><Condition name="crossed" delay="0" conditionEdge="none"><ByEntityCondition>
      <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="VRU"/></TriggeringEntities>
      <EntityCondition><TraveledDistanceCondition value="$Stop_travel"/></EntityCondition>
    </ByEntityCondition></Condition></ConditionGroup></StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def _route(name: str, *points: tuple[str, int, float]) -> str:
    waypoints = "".join(f'<Waypoint routeStrategy="shortest"><Position><LanePosition roadId="{r}" laneId="{lane}" '
                        f's="{s}"/></Position></Waypoint>' for r, lane, s in points)
    return f'<Route name="{name}" closed="false">{waypoints}</Route>'


CBNA_ROUTES = {
    # the ego north from the south arm (road 1 along s) to the north arm (road 3, against its s)
    "EGO_ROUTE": _route("ego", ("1", -1, 0.0), ("3", 1, 0.0)),
    # the bicycle west from the east arm (road 4, against s) to the west arm (road 2, against s): from the ego's right
    "VRU_ROUTE": _route("vru", ("4", 1, 150.0), ("2", 1, 150.0)),
    # the other way along the side road: the parked cars stand east of the junction, in the lane on the ego's side
    "FAR_ROUTE": _route("far", ("2", -1, 0.0), ("4", -1, 150.0)),
}


def write_cbna(root: Path, *, text: str | None = None) -> Path:
    """A CBNA-like file on :data:`XING_XODR` (centre at the origin, arms 10..160 m out), written the way Euro NCAP's
    own bicycle files write theirs: routes across the junction, ``RoutePosition`` s for the ego, the bicycle and
    two parked cars on the side road, the bicycle synchronised to the ego by route distances with a steady-state
    final speed, and a stop on the bicycle's traveled distance. The ego's front starts ``Ego_distance`` (60 m)
    short of the centre at 30 km/h; the bicycle (0.6 m wide) starts 20 m from the ego's centreline on its lane
    north of the side road's centre, the first parked car's rear ``Parked_gap`` (12 m) east of the ego's
    centreline."""
    write_tree(root)
    (root / "roads" / "x.xodr").write_text(XING_XODR)
    ego = ('<RoutePosition><RouteRef>EGO_ROUTE</RouteRef><InRoutePosition>'
           '<FromLaneCoordinates laneId="-1" pathS="${160 - $Ego_distance - 3.55}" laneOffset="0"/>'
           '</InRoutePosition></RoutePosition>')
    body = (text or CBNA).replace("EGO_ROUTE_POS", ego)
    for key, route in CBNA_ROUTES.items():
        body = body.replace(key, route)
    path = root / "cbna.xosc"
    path.write_text(body)
    return path


# --------------------------------------------------------------------- a crossing car placed by trajectories

CCC_2026 = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CCCscp 2026-like"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Ego_distance" parameterType="double" value="60"/>
    <ParameterDeclaration name="Parked_gap" parameterType="double" value="15"/>
    <ParameterDeclaration name="Parked_offset" parameterType="double" value="${1.75 + 2 + 0.9}"/>
    <ParameterDeclaration name="Delete_third" parameterType="int" value="0"/>
    <ParameterDeclaration name="Target_initS" parameterType="double" value="120"/>
    <ParameterDeclaration name="Target_syncS" parameterType="double" value="${160 + 1.75 - 1.3}"/>
  </ParameterDeclarations>
  <CatalogLocations><VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog></CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/x.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="Target"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="P1"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="P2"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="P3"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <Private entityRef="Ego">
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="${20 / 3.6}"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
          <PrivateAction><RoutingAction><FollowTrajectoryAction initialDistanceOffset="${160 - 3.55 - $Ego_distance}">
            <TimeReference><None/></TimeReference><TrajectoryFollowingMode followingMode="follow"/>
            <TrajectoryRef>EGO_TRAJECTORY</TrajectoryRef>
          </FollowTrajectoryAction></RoutingAction></PrivateAction>
        </Private>
        <Private entityRef="Target">
          <PrivateAction><RoutingAction><FollowTrajectoryAction initialDistanceOffset="$Target_initS">
            <TimeReference><None/></TimeReference><TrajectoryFollowingMode followingMode="follow"/>
            <TrajectoryRef>TARGET_TRAJECTORY</TrajectoryRef>
          </FollowTrajectoryAction></RoutingAction></PrivateAction>
        </Private>
        <Private entityRef="P1">
          <PrivateAction><TeleportAction><Position>
            <LanePosition roadId="1" laneId="-1" s="${160 - 1.75 - 0.9 - $Parked_gap - 3.55}" offset="$Parked_offset">
              <Orientation type="relative" h="${2 * pi}"/></LanePosition>
          </Position></TeleportAction></PrivateAction>
        </Private>
        <Private entityRef="P2">
          <PrivateAction><TeleportAction><Position><RelativeObjectPosition entityRef="P1" dx="-5.5" dy="0"/></Position>
          </TeleportAction></PrivateAction>
        </Private>
        <Private entityRef="P3">
          <PrivateAction><TeleportAction><Position><RelativeObjectPosition entityRef="P2" dx="-5.5" dy="0"/></Position>
          </TeleportAction></PrivateAction>
        </Private>
      </Actions>
    </Init>
    <Story name="S">
      <Act name="Modifications">
        <ManeuverGroup name="M" maximumExecutionCount="1"><Actors selectTriggeringEntities="false"/>
          <Maneuver name="Remove"><Event name="RemoveThird" priority="parallel">
            <Action name="DeleteP3"><GlobalAction><EntityAction entityRef="P3"><DeleteEntityAction/></EntityAction>
            </GlobalAction></Action>
            <StartTrigger><ConditionGroup><Condition name="c" delay="0" conditionEdge="none"><ByValueCondition>
              <ParameterCondition parameterRef="Delete_third" rule="equalTo" value="1"/>
            </ByValueCondition></Condition></ConditionGroup></StartTrigger>
          </Event></Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="rising"><ByValueCondition>
          <SimulationTimeCondition value="0" rule="greaterThan"/></ByValueCondition></Condition></ConditionGroup>
        </StartTrigger>
      </Act>
      <Act name="Collision">
        <ManeuverGroup name="G" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Target"/></Actors>
          <Maneuver name="Sync"><Event name="E" priority="override"><Action name="A"><PrivateAction>
            <SynchronizeAction masterEntityRef="Ego">
              <TargetPositionMaster><TrajectoryPosition s="${160 - 1.75 - 0.9 - 3.55}"><TrajectoryRef>EGO_TRAJECTORY</TrajectoryRef>
              </TrajectoryPosition></TargetPositionMaster>
              <TargetPosition><TrajectoryPosition s="$Target_syncS"><TrajectoryRef>TARGET_TRAJECTORY</TrajectoryRef>
              </TrajectoryPosition></TargetPosition>
              <FinalSpeed><AbsoluteSpeed value="${20 / 3.6}"><TargetTimeSteadyState time="3"/></AbsoluteSpeed></FinalSpeed>
            </SynchronizeAction></PrivateAction></Action>
            <StartTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none"><ByValueCondition>
              <SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition></Condition></ConditionGroup>
            </StartTrigger>
          </Event></Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="later" delay="0" conditionEdge="rising"><ByValueCondition>
          <SimulationTimeCondition value="0.1" rule="greaterThan"/></ByValueCondition></Condition></ConditionGroup>
        </StartTrigger>
      </Act>
    </Story>
    <StopTrigger>
      <ConditionGroup><Condition name="past" delay="0" conditionEdge="none"><ByEntityCondition>
        <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
        <EntityCondition><TraveledDistanceCondition value="${$Ego_distance + 10}"/></EntityCondition>
      </ByEntityCondition></Condition></ConditionGroup>
      <ConditionGroup><Condition name="crossed" delay="0" conditionEdge="none"><ByEntityCondition>
        <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Target"/></TriggeringEntities>
        <EntityCondition><TraveledDistanceCondition value="${1.5 * ($Target_syncS - $Target_initS)}"/></EntityCondition>
      </ByEntityCondition></Condition></ConditionGroup>
    </StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def _polyline_ref(name: str, *points: tuple[str, int, float]) -> str:
    vertices = "".join(f'<Vertex><Position><LanePosition roadId="{r}" laneId="{lane}" s="{s}"/></Position></Vertex>'
                       for r, lane, s in points)
    return f'<Trajectory name="{name}" closed="false"><Shape><Polyline>{vertices}</Polyline></Shape></Trajectory>'


CCC_2026_TRAJECTORIES = {
    # the ego north across the junction: the south arm (road 1 along s) to the north arm (road 3 against s)
    "EGO_TRAJECTORY": _polyline_ref("ego", ("1", -1, 0.0), ("3", 1, 0.0)),
    # the target east from the ego's left: the west arm (road 2 along s) to the east arm (road 4 along s)
    "TARGET_TRAJECTORY": _polyline_ref("target", ("2", -1, 0.0), ("4", -1, 150.0)),
}


def write_ccc_2026(root: Path, *, text: str | None = None) -> Path:
    """A CCCscp-like file written the way Euro NCAP's 2026 one is, on :data:`XING_XODR`: the ego and the target
    placed on straight polylines by ``initialDistanceOffset`` (no teleport), the target standing, synchronised
    (from 0.1 s) by ``TrajectoryPosition`` s so that its centre is on the ego's centreline when the ego's front
    reaches its near side, three parked cars in line along the ego's approach on the target's side (the first
    one's front ``Parked_gap`` = 15 m short of the target's near side, its side 2 m beyond the ego's lane, each
    next one 1 m behind), the third one deleted at the start when ``Delete_third`` is 1, and stops once the ego
    has passed the target's way or the target has crossed."""
    write_tree(root)
    (root / "roads" / "x.xodr").write_text(XING_XODR)
    body = text or CCC_2026
    for key, trajectory in CCC_2026_TRAJECTORIES.items():
        body = body.replace(key, trajectory)
    path = root / "ccc2026.xosc"
    path.write_text(body)
    return path


# ------------------------------------------------------------------------- a turn across an oncoming car

R1_M, R2_M, ALPHA_DEG, BETA_DEG = 1500.0, 9.0, 20.62, 48.76
"""Euro NCAP's CCFtap turn: a clothoid from radius R1 to R2 over alpha, an arc of beta at R2, the clothoid back."""

CCFTAP = """<?xml version="1.0" encoding="utf-8"?>
<OpenSCENARIO>
  <FileHeader revMajor="1" revMinor="3" date="2026-01-01T00:00:00" author="tests" description="CCFtap-like turn"/>
  <ParameterDeclarations>
    <ParameterDeclaration name="Straight" parameterType="double" value="STRAIGHT_M"/>
    <ParameterDeclaration name="Ego_syncS" parameterType="double" value="97"/>
    <ParameterDeclaration name="Target_initS" parameterType="double" value="60"/>
    <ParameterDeclaration name="Target_syncS" parameterType="double" value="156.2"/>
  </ParameterDeclarations>
  <CatalogLocations><VehicleCatalog><Directory path="catalogs/vehicles"/></VehicleCatalog></CatalogLocations>
  <RoadNetwork><LogicFile filepath="roads/x.xodr"/></RoadNetwork>
  <Entities>
    <ScenarioObject name="Ego"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
    <ScenarioObject name="Target"><CatalogReference catalogName="Vehicles" entryName="TestCar"/></ScenarioObject>
  </Entities>
  <Storyboard>
    <Init>
      <Actions>
        <Private entityRef="Ego">
          <PrivateAction><RoutingAction><FollowTrajectoryAction>
            <TimeReference><None/></TimeReference><TrajectoryFollowingMode followingMode="follow"/>
            <TrajectoryRef>EGO_SPLINE</TrajectoryRef>
          </FollowTrajectoryAction></RoutingAction></PrivateAction>
          <PrivateAction><LongitudinalAction><SpeedAction>
            <SpeedActionDynamics dynamicsShape="step" value="0" dynamicsDimension="time"/>
            <SpeedActionTarget><AbsoluteTargetSpeed value="${20 / 3.6}"/></SpeedActionTarget>
          </SpeedAction></LongitudinalAction></PrivateAction>
        </Private>
        <Private entityRef="Target">
          <PrivateAction><RoutingAction><FollowTrajectoryAction initialDistanceOffset="$Target_initS">
            <TimeReference><None/></TimeReference><TrajectoryFollowingMode followingMode="follow"/>
            <TrajectoryRef>TARGET_LINE</TrajectoryRef>
          </FollowTrajectoryAction></RoutingAction></PrivateAction>
        </Private>
      </Actions>
    </Init>
    <Story name="S">
      <Act name="Collision">
        <ManeuverGroup name="G" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Target"/></Actors>
          <Maneuver name="Sync"><Event name="E" priority="override"><Action name="A"><PrivateAction>
            <SynchronizeAction masterEntityRef="Ego">
              <TargetPositionMaster><TrajectoryPosition s="$Ego_syncS"><TrajectoryRef>EGO_SPLINE</TrajectoryRef>
              </TrajectoryPosition></TargetPositionMaster>
              <TargetPosition><TrajectoryPosition s="$Target_syncS"><TrajectoryRef>TARGET_LINE</TrajectoryRef>
              </TrajectoryPosition></TargetPosition>
              <FinalSpeed><AbsoluteSpeed value="${30 / 3.6}"><TargetDistanceSteadyState distance="20"/></AbsoluteSpeed></FinalSpeed>
            </SynchronizeAction></PrivateAction></Action>
            <StartTrigger><ConditionGroup><Condition name="t" delay="0" conditionEdge="none"><ByValueCondition>
              <SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition></Condition></ConditionGroup>
            </StartTrigger>
          </Event></Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="later" delay="0" conditionEdge="rising"><ByValueCondition>
          <SimulationTimeCondition value="0.5" rule="greaterThan"/></ByValueCondition></Condition></ConditionGroup>
        </StartTrigger>
      </Act>
      <Act name="Indicator">
        <ManeuverGroup name="I" maximumExecutionCount="1">
          <Actors selectTriggeringEntities="false"><EntityRef entityRef="Ego"/></Actors>
          <Maneuver name="On"><Event name="Blink" priority="parallel"><Action name="L"><PrivateAction><AppearanceAction>
            <LightStateAction><LightType><VehicleLight vehicleLightType="indicatorLeft"/></LightType>
            <LightState mode="flashing"/></LightStateAction></AppearanceAction></PrivateAction></Action>
            <StartTrigger><ConditionGroup><Condition name="near" delay="0" conditionEdge="none"><ByEntityCondition>
              <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
              <EntityCondition><TraveledDistanceCondition value="60"/></EntityCondition>
            </ByEntityCondition></Condition></ConditionGroup></StartTrigger>
          </Event></Maneuver>
        </ManeuverGroup>
        <StartTrigger><ConditionGroup><Condition name="go" delay="0" conditionEdge="none"><ByValueCondition>
          <SimulationTimeCondition value="0" rule="greaterOrEqual"/></ByValueCondition></Condition></ConditionGroup>
        </StartTrigger>
      </Act>
    </Story>
    <StopTrigger>
      <ConditionGroup><Condition name="past" delay="0" conditionEdge="none"><ByEntityCondition>
        <TriggeringEntities triggeringEntitiesRule="any"><EntityRef entityRef="Ego"/></TriggeringEntities>
        <EntityCondition><TraveledDistanceCondition value="${$Ego_syncS + 10}"/></EntityCondition>
      </ByEntityCondition></Condition></ConditionGroup>
    </StopTrigger>
  </Storyboard>
</OpenSCENARIO>
"""


def ncap_turn_segments(direction: int = 1) -> list[tuple[float, float, float]]:
    """The turn's ``(curvature at start, at end [1/m], length [m])`` (positive: to the left), as the files derive it."""
    import math

    k1, k2 = direction / R1_M, direction / R2_M
    clothoid = 2 * math.radians(ALPHA_DEG) / (1 / R2_M + 1 / R1_M)
    return [(k1, k2, clothoid), (k2, k2, math.radians(BETA_DEG) * R2_M), (k2, k1, clothoid), (0.0, 0.0, 40.0)]


def write_ccftap(root: Path, *, straight_m: float, text: str | None = None) -> Path:
    """A CCFtap-like file on :data:`XING_XODR`: the ego set on a ``ClothoidSpline`` from road 1's lane at s = 60 (its
    reference point 100 m short of the centre, heading north), ``straight_m`` straight, then Euro NCAP's left turn;
    the oncoming target on a straight polyline from the north arm, 60 m in by ``initialDistanceOffset``, standing and
    synchronised from 0.5 s by ``TrajectoryPosition`` s (the ego 97 m along its spline, the target at 156.2 m) at
    30 km/h with a 20 m steady state; the ego's indicator on its traveled distance; a stop once it is 10 m past the
    synchronisation point."""
    write_tree(root)
    (root / "roads" / "x.xodr").write_text(XING_XODR)
    first = ('<ClothoidSplineSegment curvatureStart="0" curvatureEnd="0" length="$Straight"><PositionStart>'
             '<LanePosition roadId="1" laneId="-1" s="60"/></PositionStart></ClothoidSplineSegment>')
    rest = "".join(f'<ClothoidSplineSegment curvatureStart="{k0!r}" curvatureEnd="{k1!r}" length="{length!r}"/>'
                   for k0, k1, length in ncap_turn_segments())
    spline = (f'<Trajectory name="turn" closed="false"><Shape><ClothoidSpline>{first}{rest}</ClothoidSpline>'
              '</Shape></Trajectory>')
    line = ('<Trajectory name="across" closed="false"><Shape><Polyline><Vertex><Position><LanePosition roadId="3" '
            'laneId="-1" s="0"/></Position></Vertex><Vertex><Position><LanePosition roadId="1" laneId="1" s="0"/>'
            '</Position></Vertex></Polyline></Shape></Trajectory>')
    body = (text or CCFTAP).replace("STRAIGHT_M", repr(straight_m)).replace("EGO_SPLINE", spline)
    path = root / "ccftap.xosc"
    path.write_text(body.replace("TARGET_LINE", line))
    return path
