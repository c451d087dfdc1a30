/* Body of the float/double Tait integrator, included by tait.c once per scalar type.
 * The includer defines R, Q, V, S (state type), T(name), QF(name), VF(name). */

void T(init)(S *s, qt_tait_method_t m, Q q0)
{
    s->method = m < QT_TAIT_METHOD_COUNT ? m : QT_TAIT_EXP;
    s->q = QF(normalize)(q0);
    s->base = s->q;
    s->n = 0;
}

/* f(q) = 1/2 q (0, d): the right-hand side over one interval in units of dtheta */
static Q T(rhs)(Q q, V d)
{
    Q p = QF(mul)(q, QF(make)(0, d.x, d.y, d.z));
    return QF(make)(p.w / 2, p.x / 2, p.y / 2, p.z / 2);
}

static Q T(axpy)(Q q, Q k, R a) { return QF(make)(q.w + a * k.w, q.x + a * k.x, q.y + a * k.y, q.z + a * k.z); }

/* Rotation vector of the group's first n increments (n-sample formula, n <= 3). */
static V T(group_rotvec)(const V *d, unsigned n)
{
    if (n == 1) return d[0];
    if (n == 2) return VF(add)(VF(add)(d[0], d[1]), VF(scale)(VF(cross)(d[0], d[1]), (R)2 / 3));
    V sum = VF(add)(VF(add)(d[0], d[1]), d[2]);
    V c13 = VF(scale)(VF(cross)(d[0], d[2]), (R)9 / 20);
    V c2 = VF(scale)(VF(cross)(d[1], VF(sub)(d[2], d[0])), (R)27 / 40);
    return VF(add)(sum, VF(add)(c13, c2));
}

void T(update_inc)(S *s, V d)
{
    switch (s->method) {
    case QT_TAIT_FIRST:
        s->q = QF(normalize)(T(axpy)(s->q, T(rhs)(s->q, d), 1));
        break;
    case QT_TAIT_RK4: {
        Q k1 = T(rhs)(s->q, d);
        Q k2 = T(rhs)(T(axpy)(s->q, k1, (R)0.5), d);
        Q k3 = T(rhs)(T(axpy)(s->q, k2, (R)0.5), d);
        Q k4 = T(rhs)(T(axpy)(s->q, k3, 1), d);
        Q sum = T(axpy)(T(axpy)(T(axpy)(k1, k2, 2), k3, 2), k4, 1);
        s->q = QF(normalize)(T(axpy)(s->q, sum, (R)1 / 6));
        break;
    }
    case QT_TAIT_CONING2:
    case QT_TAIT_CONING3: {
        unsigned len = qt_tait_group_len(s->method);
        s->inc[s->n++] = d;
        s->q = QF(normalize)(QF(mul)(s->base, QF(from_rotvec)(T(group_rotvec)(s->inc, s->n))));
        if (s->n == len) {
            s->base = s->q;
            s->n = 0;
        }
        break;
    }
    case QT_TAIT_EXP:
    default:
        s->q = QF(normalize)(QF(mul)(s->q, QF(from_rotvec)(d)));
        break;
    }
}

void T(update_rate)(S *s, V w, R dt) { T(update_inc)(s, VF(scale)(w, dt)); }
