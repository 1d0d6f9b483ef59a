% plantorv: checks a goal (set of atoms) against the knowledge base before planning (clingo 5.8).
%
% Input facts (plantorv.knowledge.checks):
%   goal(in(O,T)). goal(on(A,B)). goal(on_table(O)). goal(clear(O)). goal(at_region(O,R)).
%   init(G): G holds in the current state.   object(O). type(O,Ty). region(R). graspable(O).
%
% Output: error(Kind,X,Y) — goals that cannot all hold; warning(Kind,X,Y); satisfied(G).

% Where each goal puts an object; an object has one place.
place(O,T) :- goal(in(O,T)).
place(O,B) :- goal(on(O,B)).
place(O,R) :- goal(at_region(O,R)).
place(O,table) :- goal(on_table(O)).
error(two_places,O,(P1,P2)) :- place(O,P1), place(O,P2), P1 < P2.

% Stacks: one object directly on another, no cycles, nothing on something that must stay clear.
error(two_on_one,B,(A1,A2)) :- goal(on(A1,B)), goal(on(A2,B)), A1 < A2.
goal_above(A,B) :- goal(on(A,B)).
goal_above(A,C) :- goal(on(A,B)), goal_above(B,C).
error(stack_cycle,A,none) :- goal_above(A,A), not goal(on(A,A)).
error(on_itself,A,none) :- goal(on(A,A)).
error(on_itself,A,none) :- goal(in(A,A)).
error(covered_but_clear,B,A) :- goal(clear(B)), goal(on(A,B)).

% Types: in/2 needs a tray, on/2 a non-tray support, trays and robot parts do not move.
error(not_a_tray,T,O) :- goal(in(O,T)), object(T), not type(T,tray).
error(onto_tray,B,A) :- goal(on(A,B)), type(B,tray).
error(moves_fixed,O,Ty) :- place(O,_), type(O,Ty), Ty = (tray;robot).
error(unknown_symbol,X,none) :- goal(in(X,_)), not object(X).
error(unknown_symbol,X,none) :- goal(in(_,X)), not object(X).
error(unknown_symbol,X,none) :- goal(on(X,_)), not object(X).
error(unknown_symbol,X,none) :- goal(on(_,X)), not object(X).
error(unknown_symbol,X,none) :- goal(on_table(X)), not object(X).
error(unknown_symbol,X,none) :- goal(clear(X)), not object(X).
error(unknown_symbol,X,none) :- goal(at_region(X,_)), not object(X).
error(unknown_region,R,none) :- goal(at_region(_,R)), not region(R).

% Already true now (not an error: the planner has less to do).
satisfied(G) :- goal(G), init(G).
% Objects that must move but the gripper cannot take (too wide, uncertain depth, out of reach).
moves(O) :- goal(G), not init(G), place(O,_), G = in(O,_).
moves(O) :- goal(G), not init(G), G = on(O,_).
moves(O) :- goal(G), not init(G), G = at_region(O,_).
moves(O) :- goal(G), not init(G), G = on_table(O).
warning(ungraspable,O,none) :- moves(O), object(O), not graspable(O), not type(O,tray), not type(O,robot).

% The scene itself looks wrong around an object the goal involves (see relations.lp integrity checks).
involved(O) :- place(O,_).
involved(T) :- place(_,T).
warning(inconsistent,O,K) :- involved(O), inconsistent(O,K).

#show error/3.
#show warning/3.
#show satisfied/1.
