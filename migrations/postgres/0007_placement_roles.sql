-- Placements became a closed set with roles and the posture a closed set
-- (server/src/placement.rs). The older placement names are stored as the placement
-- they name, one alias at a time and only where the session has no stream at that
-- placement yet (a stream keeps its older name otherwise: it is read as its alias).
update streams set placement = 'handle' where placement = 'drill'
    and not exists (select 1 from streams o where o.session_id = streams.session_id and o.placement = 'handle');
update streams set placement = 'handle' where placement = 'tool'
    and not exists (select 1 from streams o where o.session_id = streams.session_id and o.placement = 'handle');
update streams set placement = 'handle' where placement = 'grip'
    and not exists (select 1 from streams o where o.session_id = streams.session_id and o.placement = 'handle');
update streams set placement = 'deck' where placement = 'scooter'
    and not exists (select 1 from streams o where o.session_id = streams.session_id and o.placement = 'deck');
update streams set placement = 'hip' where placement = 'pelvis'
    and not exists (select 1 from streams o where o.session_id = streams.session_id and o.placement = 'hip');
update streams set placement = 'shank' where placement = 'shin'
    and not exists (select 1 from streams o where o.session_id = streams.session_id and o.placement = 'shank');
-- Postures under another spelling take the posture's name; anything else stored as
-- a posture (a joint angle such as the demo's elbow_90) moves to the condition.
update sessions set posture = 'standing' where lower(trim(posture)) in ('standing', 'stand');
update sessions set posture = 'seated' where lower(trim(posture)) in ('seated', 'sitting', 'sit');
update sessions set posture = 'recumbent' where lower(trim(posture)) in ('recumbent', 'lying', 'supine', 'prone');
update sessions set posture = '' where trim(posture) = '';
update sessions
    set condition = case when condition = '' then posture else condition || '_' || posture end,
        posture = ''
    where posture not in ('', 'standing', 'seated', 'recumbent');
