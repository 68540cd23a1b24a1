"""NEAT speciation: MultiNEAT's dynamic compatibility threshold, and all pairwise genome distances at once.

neat-python's compatibility threshold is fixed; MultiNEAT (the thesis's library, Appendix B) moves it to
keep the number of species in a range: :class:`DynamicSpeciesSet` does (the ``[DynamicSpeciesSet]``
section of a config). :class:`DistanceMatrix` computes the distances it asks for on dense gene matrices.
"""

from __future__ import annotations

import copy
import itertools
from typing import TYPE_CHECKING

import neat
import numpy as np
from neat.config import ConfigParameter, DefaultClassConfig

if TYPE_CHECKING:
    from navtactic.learn.neat.genome import ObjectGenome


class DynamicSpeciesSet(neat.DefaultSpeciesSet):
    """Speciation whose threshold moves to keep the number of species in a range (MultiNEAT's
    DynamicCompatibility with MinSpecies, MaxSpecies, CompatTresholdModifier, MinCompatTreshold)."""

    species: dict[int, neat.species.Species]
    indexer: itertools.count[int]

    @classmethod
    def parse_config(cls, param_dict: dict[str, str]) -> DefaultClassConfig:
        return DefaultClassConfig(
            param_dict,
            [
                ConfigParameter("compatibility_threshold", float),
                ConfigParameter("min_species", int),
                ConfigParameter("max_species", int),
                ConfigParameter("threshold_modifier", float),
                ConfigParameter("min_threshold", float),
                ConfigParameter("matrix_distances", bool, False),
            ],
            "DynamicSpeciesSet",
        )

    def __init__(self, config, reporters):
        super().__init__(config, reporters)
        self.threshold = config.compatibility_threshold

    def speciate(self, config: neat.Config, population: dict[int, neat.DefaultGenome], generation: int) -> None:
        """Speciate at the current threshold, then move the threshold by one step (MultiNEAT). Where the
        population splits into so many species that neat-python's reproduction cannot give each two
        members (more than twice MaxSpecies), the threshold is raised and the split redone (ours)."""
        c = self.species_set_config
        saved = {sid: copy.copy(s) for sid, s in self.species.items()}
        next_id = next(self.indexer)
        if c.matrix_distances:
            distances = DistanceMatrix(
                [s.representative for s in saved.values()] + list(population.values()), config.genome_config
            )
        else:
            distances = neat.species.GenomeDistanceCache(config.genome_config)
        while True:
            self.indexer = itertools.count(next_id)
            self.species = {sid: copy.copy(s) for sid, s in saved.items()}
            c.compatibility_threshold = self.threshold
            self._speciate_once(population, generation, self.threshold, distances)
            if len(self.species) <= min(2 * c.max_species, len(population) // 3):
                break
            self.threshold += c.threshold_modifier
        if len(self.species) < c.min_species:
            self.threshold = max(c.min_threshold, self.threshold - c.threshold_modifier)
        elif len(self.species) > c.max_species:
            self.threshold += c.threshold_modifier

    def _speciate_once(self, population, generation, threshold, distances) -> None:
        """neat-python's ``DefaultSpeciesSet.speciate`` with a given threshold and a distance cache
        shared by the retries."""
        unspeciated = sorted(population)
        representatives, members = {}, {}
        for sid in sorted(self.species):
            s = self.species[sid]
            _, rep = min(((distances(s.representative, population[g]), g) for g in unspeciated), key=lambda x: x[0])
            representatives[sid], members[sid] = rep, [rep]
            unspeciated.remove(rep)
        for gid in unspeciated:
            g = population[gid]
            candidates = [(distances(population[rid], g), sid) for sid, rid in representatives.items()]
            candidates = [x for x in candidates if x[0] < threshold]
            if candidates:
                members[min(candidates, key=lambda x: x[0])[1]].append(gid)
            else:
                sid = next(self.indexer)
                representatives[sid], members[sid] = gid, [gid]
        self.genome_to_species = {}
        for sid in sorted(representatives):
            s = self.species.get(sid)
            if s is None:
                s = self.species[sid] = neat.species.Species(sid, generation)
            for gid in members[sid]:
                self.genome_to_species[gid] = sid
            s.update(population[representatives[sid]], {gid: population[gid] for gid in members[sid]})


class DistanceMatrix:
    """All pairwise ``GridGenome.distance`` values of a set of genomes, computed at once on dense gene
    matrices (one row of numpy work per genome instead of one call per pair). Same values up to the
    summation order (a few ulp), so a run with it is not bit-identical to one without it.
    Called like neat-python's ``GenomeDistanceCache``: ``distances(genome0, genome1)``."""

    def __init__(self, genomes: list[ObjectGenome], config: neat.genome.DefaultGenomeConfig) -> None:
        self.index: dict[int, int] = {}
        uniq: list[ObjectGenome] = []
        for g in genomes:
            if id(g) not in self.index:
                self.index[id(g)] = len(uniq)
                uniq.append(g)
        self.genomes = uniq  # keeps the objects alive, so their ids stay theirs
        arrs = [g.arrays() for g in uniq]
        n = len(uniq)
        coeff, disjoint_coeff = config.compatibility_weight_coefficient, config.compatibility_disjoint_coefficient
        # links: weight (0 where absent), enabled flag, presence
        ckeys = np.unique(np.concatenate([a[4] for a in arrs])) if n else np.zeros(0, np.int64)
        w = np.zeros((n, len(ckeys)))
        e = np.zeros((n, len(ckeys)))
        cp = np.zeros((n, len(ckeys)), dtype=bool)
        # nodes: bias, response, time constant, activation and aggregation codes, presence
        nkeys = np.unique(np.concatenate([a[0] for a in arrs])) if n else np.zeros(0, np.int64)
        nv = np.zeros((n, len(nkeys), 3))
        act = np.full((n, len(nkeys)), -1, dtype=np.int64)
        agg = np.full((n, len(nkeys)), -1, dtype=np.int64)
        npres = np.zeros((n, len(nkeys)), dtype=bool)
        for i, (nk, nvals, _, nc, code, cv) in enumerate(arrs):
            pos = np.searchsorted(ckeys, code)
            w[i, pos], e[i, pos], cp[i, pos] = cv[:, 0], cv[:, 1], True
            pos = np.searchsorted(nkeys, nk)
            nv[i, pos], npres[i, pos] = nvals, True
            act[i, pos], agg[i, pos] = nc[:, 0], nc[:, 1]
        self.coeff, self.disjoint_coeff = coeff, disjoint_coeff
        self.w, self.e, self.cp, self.nv, self.act, self.agg, self.npres = w, e, cp, nv, act, agg, npres
        self.ccount, self.ncount = cp.sum(axis=1), npres.sum(axis=1)
        self.rows: dict[int, np.ndarray] = {}

    def row(self, i: int) -> np.ndarray:
        """Distances of genome ``i`` to all genomes (computed when first asked: speciation needs the
        rows of the species' representatives only)."""
        d = self.rows.get(i)
        if d is not None:
            return d
        coeff, disjoint_coeff = self.coeff, self.disjoint_coeff
        npres, nv, act, agg, ncount = self.npres, self.nv, self.act, self.agg, self.ncount
        both = npres[i] & npres
        common = both.sum(axis=1)
        diff = (np.abs(nv[i] - nv).sum(axis=2) * both).sum(axis=1)
        diff += ((act[i] != act) & both).sum(axis=1) + ((agg[i] != agg) & both).sum(axis=1)
        size = np.maximum(ncount[i], ncount)
        d = np.where(
            size > 0, (diff * coeff + disjoint_coeff * (ncount[i] + ncount - 2 * common)) / np.maximum(size, 1), 0
        )
        cp, w, e, ccount = self.cp, self.w, self.e, self.ccount
        both = cp[i] & cp
        common = both.sum(axis=1)
        diff = (np.abs(w[i] - w) * both).sum(axis=1) + ((e[i] != e) & both).sum(axis=1)
        size = np.maximum(ccount[i], ccount)
        d = d + np.where(
            size > 0, (diff * coeff + disjoint_coeff * (ccount[i] + ccount - 2 * common)) / np.maximum(size, 1), 0
        )
        self.rows[i] = d
        return d

    def __call__(self, genome0, genome1) -> float:
        i, j = self.index[id(genome0)], self.index[id(genome1)]
        if j in self.rows and i not in self.rows:
            return float(self.rows[j][i])
        return float(self.row(i)[j])
