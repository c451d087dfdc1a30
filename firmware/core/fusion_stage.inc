/* The stages of a fusion correction, one list for the float path (fusion.c, which says what each
 * does: "the correction, in stages") and the fixed one (fusionx.c), which run them alike. */
enum { ST_NONE, ST_MEANS, ST_REST, ST_LP, ST_TURN, ST_HI, ST_HIV, ST_HI2, ST_HI3, ST_HI4, ST_MAG, ST_HEAD, ST_BIAS, ST_BIAS2, ST_BIAS3, ST_MEAS /* + index */ };

/* the most stages a window needs, by mode: gyro means, rest, three rest measurements (5); 6D means
 * to bias3 (7) and two motion measurements; 9D also the hard iron's five and the heading's two */
static const uint8_t st_max[3] = {5, 9, 16};
