// Type declarations of correspondence.mjs: measuring, colouring and saving a correspondence.

import type { Matches } from './lbssd.js';

/** Codes as Descriptors hold them. */
export interface CodeSet {
  bits: number;
  bytes: Uint8Array;
  count: number;
}

/** CMC hit rate at `percent` % of B (expected ranks, ties at their expectation), over every vertex of A. */
export declare function hitRate(a: CodeSet, b: CodeSet, truth: Uint32Array, percent: number): number;
/** Share of A's vertices whose top-1 match is the true vertex. */
export declare function top1Rate(ab: Matches, truth: Uint32Array): number;
/** Mutual nearest-neighbour pairs. */
export declare function mutualCount(ab: Matches, ba: Matches): number;
/** Colours of A by position (RGB 0.15–1, 3 per vertex). */
export declare function positionColours(positions: Float32Array): Float32Array;
/** Colours through a map: vertex j takes the colour of its image (B from A with `ba`, or A from B with a map A → B). */
export declare function matchedColours(coloursA: Float32Array, ba: Matches | Uint32Array): Float32Array;
/** `lbssd match`'s text: one line per vertex of A, "<vertex of B> <Hamming distance>". */
export declare function correspondenceText(ab: Matches): string;
/** `lbssd correspond`'s map file: one line per vertex of A, "<vertex of B>". */
export declare function mapText(map: Uint32Array | number[]): string;
