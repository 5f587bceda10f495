"""Matching attractors across parameter values, so that one keeps its id while it exists.

`match_sets` is Attractors.jl's `MatchBySSSetDistance` (its `_matching_map_distances`):
every pair (new attractor, old attractor) with its set distance, sorted ascending; the
list is walked once, skipping pairs whose new attractor is already matched or whose
old id is already taken; a pair closer than `threshold` (strictly) gives the new
attractor the old id, a farther one gives it a fresh id. So with `threshold = inf`
every attractor is matched while old ids last, and a finite threshold lets one be
born or die beside others that continue.

`match_sequentially` does this along a 1-D range, each value against the previous one,
or (`use_vanished`) against the latest instance of every id seen so far, so that an
attractor that vanishes and comes back gets its old id (Attractors.jl's default for a
finite threshold). `match_grid` does it over a 2-D grid in C order, each value against
its neighbours already matched (the previous value along each axis).

`events` reads births, deaths, merges and splits off the matched ids along a range: a
death of id d at value j is a **merge** into k when at least half of d's cells at value
j - 1 lie in the cells of k at value j, k an attractor present at both values (an
attractor-merging crisis: two chaotic attractors become one, whose set covers both);
a birth is a **split** from k the other way round. Attractors.jl reports none of these;
it leaves them to be read off the ids.
"""

import numpy as np

__all__ = ["match_sets", "match_sequentially", "match_grid", "events"]


def match_sets(new: dict, old: dict, distance, threshold: float, next_id: int, angles=()):
    """(`{new key: id}`, next free id): the greedy matching of the module docstring.

    `new`, `old`: {key: points (m, n)}; `distance(a, b, angles)` a set distance."""
    pairs = sorted(
        (distance(new[k], old[i], angles), k, i) for k in sorted(new) for i in sorted(old)
    )
    mapping, used = {}, set()
    for d, k, i in pairs:
        if k in mapping or i in used:
            continue
        if d < threshold:
            mapping[k] = i
            used.add(i)
        else:
            mapping[k] = next_id
            next_id += 1
    for k in sorted(new):
        if k not in mapping:
            mapping[k] = next_id
            next_id += 1
    return mapping, next_id


def match_sequentially(slices, distance, threshold, *, use_vanished=None, angles=()):
    """Global ids along a range: `slices` is a list of {local key: points}; returns a
    list of {local key: id}. The first slice keeps its keys as ids.

    `use_vanished` (None: `threshold` is finite): match against every id seen so far
    (its latest set), not only the previous value's."""
    if use_vanished is None:
        use_vanished = bool(np.isfinite(threshold))
    out, ghosts, previous = [], {}, {}
    next_id = 1
    for index, current in enumerate(slices):
        if index == 0:
            mapping = {k: k for k in current}
            next_id = max([next_id - 1, *current]) + 1 if current else next_id
        else:
            old = ghosts if use_vanished else previous
            mapping, next_id = match_sets(current, old, distance, threshold, next_id, angles)
        previous = {mapping[k]: points for k, points in current.items()}
        ghosts.update(previous)
        out.append(mapping)
    return out


def match_grid(slices, shape, distance, threshold, *, angles=()):
    """Global ids over a 2-D grid: `slices` a list in C order of {local key: points};
    each value is matched against the ids of its neighbours before it along each axis
    (the one along the last axis first, where both hold an id)."""
    rows, columns = shape
    out = [None] * (rows * columns)
    sets = [None] * (rows * columns)
    next_id = 1
    for i in range(rows):
        for j in range(columns):
            flat = i * columns + j
            current = slices[flat]
            old = {}
            for neighbour in ((i, j - 1), (i - 1, j)):
                if neighbour[0] < 0 or neighbour[1] < 0:
                    continue
                for key, points in sets[neighbour[0] * columns + neighbour[1]].items():
                    old.setdefault(key, points)
            if not old:
                mapping = {}
                for k in sorted(current):
                    mapping[k] = next_id
                    next_id += 1
            else:
                mapping, next_id = match_sets(current, old, distance, threshold, next_id, angles)
            out[flat] = mapping
            sets[flat] = {mapping[k]: points for k, points in current.items()}
    return out


def events(ids_by_value, cells_by_value, values, name):
    """Births, deaths, merges and splits along a range (module docstring).

    `ids_by_value`: per value, the set of ids present; `cells_by_value`: per value,
    {id: sorted cell ids}; `values`: the parameter's values; `name` its name. Returns a
    list of dicts {"kind", "id", "index", name, and "into" (merge) or "from" (split)}."""
    out = []
    for j in range(1, len(ids_by_value)):
        before, after = set(ids_by_value[j - 1]), set(ids_by_value[j])
        both = before & after
        at = {"index": j, name: float(values[j])}
        for d in sorted(before - after):
            into = _covering(cells_by_value[j - 1][d], {k: cells_by_value[j][k] for k in both})
            if into is None:
                out.append({"kind": "death", "id": d, **at})
            else:
                out.append({"kind": "merge", "id": d, "into": into, **at})
        for b in sorted(after - before):
            source = _covering(cells_by_value[j][b], {k: cells_by_value[j - 1][k] for k in both})
            if source is None:
                out.append({"kind": "birth", "id": b, **at})
            else:
                out.append({"kind": "split", "id": b, "from": source, **at})
    return out


def _covering(cells, candidates):
    """The candidate whose cells hold at least half of `cells` (the most), or None."""
    cells = np.asarray(cells)
    if cells.size == 0:
        return None
    best, share = None, 0.5
    for key in sorted(candidates):
        inside = np.isin(cells, candidates[key]).mean()
        if inside >= share:
            best, share = key, inside
    return best
