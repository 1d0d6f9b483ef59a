% plantorv: relations derived from scene geometry (clingo 5.8).
%
% Input facts (written by plantorv.knowledge.facts; all lengths integer millimetres):
%   object(O). type(O,Ty). color(O,C). size_class(O,S). tag(O,"text").
%   pos(O,X,Y,Z)        centre of O's 3-D box; z up. Base frame, or the table frame built from the
%                       support plane when the scene has camera-frame positions only.
%   size(O,SX,SY,SZ)    extent of the box along x, y, z. Its bottom is the surface O rests on.
%   spread(O,S)         MAD of the depths under the mask (mm); confidence(O,P) in percent.
%   grip_width(O,W)     narrow side of O's own footprint (optional; from SceneObject.footprint_m).
%   frame(base|camera). table_z(Z): height of the table top.
%   arm(A). arm_base(A,X,Y,Z). arm_reach(A,Max,Min).
%   region(R). region_between(R,T1,T2). region_center(R,X,Y). region_radius(R,Rad).
%
% Tolerances. Each default is overridable with `-c name=value` (clingo) or `--const name=value`
% (plantorv facts/explain).

% Vertical slack for "rests on": measured depth noise is ~1-2 % of range (5-15 mm at 0.5-1 m) and a
% box centre is estimated from the visible top face, so contacts are judged to within 15 mm.
#const z_tol_mm = 15.
% A footprint may overhang its support (tray outline, block top) by this much: mask edges and
% bounding boxes are a few pixels (~5-10 mm at 0.7 m) too large.
#const xy_tol_mm = 10.
% An object is on a tray's floor when its bottom lies between the tray's bottom - z_tol_mm and
% bottom + floor_max_mm (floor thickness, 5 mm for the sim trays, plus noise).
#const floor_max_mm = 30.
% Robotiq 2F-85: 85 mm stroke; keep a margin for approach error, so the narrower horizontal side of an
% object must be at most gripper_open_mm - grip_margin_mm.
#const gripper_open_mm = 85.
#const grip_margin_mm = 10.
% Depth is "confident" when the spread under the mask is small and the annotator was sure enough.
#const max_spread_mm = 15.
#const min_confidence_pct = 30.
% Boxes are axis-aligned in the base frame, so a tray turned by a few degrees has a box up to ~20 mm
% larger on each side than the tray: a footprint must reach deeper than this into a tray's box, on
% both axes, before "partly in the tray, partly on the table" is reported.
#const wall_tol_mm = 25.
% Spatial hash cell for grounding speed only: every answer is independent of its value.
#const cell_mm = 100.

% ---------------------------------------------------------------- geometry helpers
box(O,X-SX/2,X+SX/2,Y-SY/2,Y+SY/2,Z-SZ/2,Z+SZ/2) :- pos(O,X,Y,Z), size(O,SX,SY,SZ).
extent(O,X0,X1,Y0,Y1) :- box(O,X0,X1,Y0,Y1,_,_).
extent(R,X-Rad,X+Rad,Y-Rad,Y+Rad) :- region_center(R,X,Y), region_radius(R,Rad).
% Entities whose (tolerance-grown) footprints share a cell are candidates for a relation; this keeps
% grounding linear in the number of objects for spread-out scenes instead of quadratic.
cell(E,CX,CY) :- extent(E,X0,X1,Y0,Y1),
    CX = (X0-xy_tol_mm)/cell_mm..(X1+xy_tol_mm)/cell_mm,
    CY = (Y0-xy_tol_mm)/cell_mm..(Y1+xy_tol_mm)/cell_mm.
near(A,B) :- cell(A,CX,CY), cell(B,CX,CY), A != B.

tray(T) :- type(T,tray).
movable(O) :- object(O), not type(O,tray), not type(O,robot).
located(O) :- pos(O,_,_,_).
unlocated(O) :- object(O), not located(O).

% ---------------------------------------------------------------- in(O,T)
% O's centre is over tray T's outline.
over(O,T) :- near(O,T), tray(T), movable(O), pos(O,X,Y,_), box(T,X0,X1,Y0,Y1,_,_),
    X0 <= X, X <= X1, Y0 <= Y, Y <= Y1.
% ...its whole footprint lies inside the outline (within xy_tol_mm)...
footprint_inside(O,T) :- over(O,T), box(O,A0,A1,B0,B1,_,_), box(T,X0,X1,Y0,Y1,_,_),
    A0 >= X0-xy_tol_mm, A1 <= X1+xy_tol_mm, B0 >= Y0-xy_tol_mm, B1 <= Y1+xy_tol_mm.
% ...and it rests on the tray floor.
on_floor(O,T) :- over(O,T), box(O,_,_,_,_,Z0,_), box(T,_,_,_,_,T0,_),
    Z0 >= T0-z_tol_mm, Z0 <= T0+floor_max_mm.
in(O,T) :- footprint_inside(O,T), on_floor(O,T).

% ---------------------------------------------------------------- on(A,B), on_table(O), clear(O)
% A's centre is over B's top face (within xy_tol_mm) and A's bottom touches B's top (within z_tol_mm).
on(A,B) :- near(A,B), movable(A), movable(B), pos(A,X,Y,_), box(A,_,_,_,_,Z0,_),
    box(B,X0,X1,Y0,Y1,_,Z1), X0-xy_tol_mm <= X, X <= X1+xy_tol_mm,
    Y0-xy_tol_mm <= Y, Y <= Y1+xy_tol_mm, |Z0-Z1| <= z_tol_mm.
table_level(O) :- box(O,_,_,_,_,Z0,_), table_z(TZ), |Z0-TZ| <= z_tol_mm.
% Its footprint is not inside a tray outline (a centre over a turned tray's box corner is not enough).
fp_in_tray(O) :- footprint_inside(O,_).
on_table(O) :- movable(O), table_level(O), not fp_in_tray(O), not stacked(O).
stacked(A) :- on(A,_).
covered(B) :- on(_,B).
clear(O) :- movable(O), located(O), not covered(O).

% ---------------------------------------------------------------- regions and between(O,T1,T2)
% A region (e.g. between two trays) is a disc on the table computed by facts.py: centred midway
% between the trays' facing edges, radius half the gap minus a margin (see facts.py BETWEEN_*).
% |dx|,|dy| <= Rad first: it keeps the squared distance within clingo's 32-bit integers.
at_region(O,R) :- on_table(O), near(O,R), region(R), pos(O,X,Y,_), region_center(R,CX,CY),
    region_radius(R,Rad), |X-CX| <= Rad, |Y-CY| <= Rad, (X-CX)**2 + (Y-CY)**2 <= Rad**2.
between(O,T1,T2) :- at_region(O,R), region_between(R,T1,T2).

% ---------------------------------------------------------------- matching(O,T)
matching(O,T) :- movable(O), tray(T), color(O,C), color(T,C).

% ---------------------------------------------------------------- graspable(O)
% grip_width(O,W): the narrow side of O's own footprint, when perception knows it (the gripper turns
% about z to meet it); otherwise the narrower side of the axis-aligned box, which is conservative.
fits_gripper(O) :- movable(O), grip_width(O,W), W <= gripper_open_mm-grip_margin_mm.
fits_gripper(O) :- movable(O), not grip_width(O,_), size(O,SX,_,_), SX <= gripper_open_mm-grip_margin_mm.
fits_gripper(O) :- movable(O), not grip_width(O,_), size(O,_,SY,_), SY <= gripper_open_mm-grip_margin_mm.
high_spread(O) :- spread(O,S), S > max_spread_mm.
low_confidence(O) :- confidence(O,P), P < min_confidence_pct.
depth_confident(O) :- located(O), not high_spread(O), not low_confidence(O).
% Reach: 3-D distance from the arm base at most Max, horizontal distance at least Min (the UR's
% dead zone around its base axis). Box tests first keep the squares within 32-bit integers.
reachable(O,A) :- movable(O), frame(base), arm(A), pos(O,X,Y,Z), arm_base(A,BX,BY,BZ),
    arm_reach(A,Max,Min), |X-BX| <= Max, |Y-BY| <= Max, |Z-BZ| <= Max,
    (X-BX)**2 + (Y-BY)**2 + (Z-BZ)**2 <= Max**2, (X-BX)**2 + (Y-BY)**2 >= Min**2.
% Without T_base_camera the arm's position is unknown: reach is assumed (reported by explain).
reachable(O,A) :- movable(O), located(O), frame(camera), arm(A).
graspable(O) :- fits_gripper(O), depth_confident(O), reachable(O,_).

% ---------------------------------------------------------------- integrity checks
% Two tray outlines overlap and O is in both.
inconsistent(O,in_two_trays) :- in(O,T1), in(O,T2), T1 < T2.
% Partly inside a tray and partly on the table: on the table, yet its footprint reaches more than
% wall_tol_mm into the tray's outline on both axes (it would cut through the wall).
intrudes(O,T) :- near(O,T), tray(T), movable(O), box(O,A0,A1,B0,B1,_,_), box(T,X0,X1,Y0,Y1,_,_),
    A1 > X0+wall_tol_mm, A0 < X1-wall_tol_mm, B1 > Y0+wall_tol_mm, B0 < Y1-wall_tol_mm.
inconsistent(O,in_tray_and_on_table) :- on_table(O), intrudes(O,_).
% A chain of on/2 that returns to where it started.
above(A,B) :- on(A,B).
above(A,C) :- on(A,B), above(B,C).
inconsistent(O,stack_cycle) :- above(O,O).
% Nothing holds it up: floating, or sunk into the table (bad depth).
supported(O) :- in(O,_).
supported(O) :- on(O,_).
supported(O) :- on_table(O).
below_table(O) :- movable(O), box(O,_,_,_,_,Z0,_), table_z(TZ), Z0 < TZ-z_tol_mm.
inconsistent(O,below_table) :- below_table(O), not supported(O).
inconsistent(O,unsupported) :- movable(O), located(O), not supported(O), not below_table(O).

#show in/2.
#show on/2.
#show on_table/1.
#show clear/1.
#show at_region/2.
#show between/3.
#show matching/2.
#show fits_gripper/1.
#show depth_confident/1.
#show reachable/2.
#show graspable/1.
#show unlocated/1.
#show inconsistent/2.
