// SGP4/SDP4 after Vallado, Crawford, Hujsak & Kelso (2006), "Revisiting Spacetrack Report #3", AIAA 2006-6753.
//
// Variable names follow the paper's reference code (sgp4unit) so that every expression can be checked against it;
// the order of floating-point operations is kept as there, because the verification output (tcppver.out) is
// matched to ~1e-8 km. The structure differs: the constant part of the record (`Record`) is built once, the part
// that varies with time (`MeanState`) is local to each propagation, which keeps `propagate` const.
#include "umbra/geo/sgp4.hpp"

#include <cmath>

#include "umbra/base/constants.hpp"

namespace umbra::geo {

namespace {

constexpr double k_x2o3 = 2.0 / 3.0;

struct GravityConstants {
    double tumin, mu, radiusearthkm, xke, j2, j3, j4, j3oj2;
};

/// The constants of sgp4unit's getgravconst: μ [km³/s²], Earth radius [km], J2, J3, J4; xke [1/min] as given by
/// Spacetrack Report #3 for wgs72_old, else from μ and the radius: xke = 60 / sqrt(R³/μ).
GravityConstants gravity_constants(GravityModel model) {
    GravityConstants g{};
    const auto set = [&g](double mu, double radius_km, double j2, double j3, double j4) {
        g.mu = mu;
        g.radiusearthkm = radius_km;
        g.xke = 60.0 / std::sqrt(g.radiusearthkm * g.radiusearthkm * g.radiusearthkm / g.mu);
        g.j2 = j2;
        g.j3 = j3;
        g.j4 = j4;
    };
    switch (model) {
        case GravityModel::wgs72_old:  // Spacetrack Report #3 low-precision values
            set(398600.79964, 6378.135, 0.001082616, -0.00000253881, -0.00000165597);
            g.xke = 0.0743669161;
            break;
        case GravityModel::wgs72:
            set(398600.8, 6378.135, 0.001082616, -0.00000253881, -0.00000165597);
            break;
        case GravityModel::wgs84:
            set(398600.5, 6378.137, 0.00108262998905, -0.00000253215306, -0.00000161098761);
            break;
    }
    g.tumin = 1.0 / g.xke;
    g.j3oj2 = g.j3 / g.j2;
    return g;
}

}  // namespace

namespace detail {
/// The long-period periodic coefficients of one perturbing body (dscom, used by dpper).
struct BodyPeriodics {
    double e2 = 0, e3 = 0, i2 = 0, i3 = 0, l2 = 0, l3 = 0, l4 = 0, gh2 = 0, gh3 = 0, gh4 = 0, h2 = 0, h3 = 0;
};

// Everything fixed at initialisation (sgp4init's satrec, without the time-varying members).
struct Sgp4Record {
    Tle tle;
    GravityConstants g{};
    Sgp4OpsMode mode = Sgp4OpsMode::improved;
    Sgp4Error init_error = Sgp4Error::none;

    // Elements (radians, rad/min) after un-Kozai and, for deep space, epoch periodics.
    double bstar = 0, ecco = 0, argpo = 0, inclo = 0, mo = 0, no_kozai = 0, no_unkozai = 0, nodeo = 0;
    double epoch_days1950 = 0;  // days since 1949-12-31 00:00 UTC

    // Near-Earth.
    int isimp = 0;
    bool deep = false;
    double aycof = 0, con41 = 0, cc1 = 0, cc4 = 0, cc5 = 0, d2 = 0, d3 = 0, d4 = 0, delmo = 0, eta = 0, argpdot = 0,
           omgcof = 0, sinmao = 0, t2cof = 0, t3cof = 0, t4cof = 0, t5cof = 0, x1mth2 = 0, x7thm1 = 0, mdot = 0,
           nodedot = 0, xlcof = 0, xmcof = 0, nodecf = 0;

    // Deep space.
    int irez = 0;
    double d2201 = 0, d2211 = 0, d3210 = 0, d3222 = 0, d4410 = 0, d4422 = 0, d5220 = 0, d5232 = 0, d5421 = 0,
           d5433 = 0, dedt = 0, del1 = 0, del2 = 0, del3 = 0, didt = 0, dmdt = 0, dnodt = 0, domdt = 0, peo = 0,
           pgho = 0, pho = 0, pinco = 0, plo = 0, gsto = 0, xfact = 0, xlamo = 0, zmol = 0, zmos = 0;
    // Long-period periodic coefficients: the Sun's are sgp4unit's se2, se3, si2, si3, sl2 … sl4, sgh2 … sgh4, sh2,
    // sh3; the Moon's ee2, e3, xi2, xi3, xl2 … xl4, xgh2 … xgh4, xh2, xh3.
    BodyPeriodics sun, moon;
};
}  // namespace detail

namespace {

using Record = detail::Sgp4Record;

// Time-varying mean elements and the resonance integrator state (the rest of Vallado's satrec).
struct MeanState {
    double t = 0;  // minutes since epoch
    double em = 0, inclm = 0, argpm = 0, nodem = 0, mm = 0, nm = 0;
    double atime = 0, xli = 0, xni = 0, dndt = 0;
};

// dscom's terms of one perturbing body.
struct BodyTerms {
    double s1, s2, s3, s4, s5, s6, s7, z1, z2, z3, z11, z12, z13, z21, z22, z23, z31, z32, z33;
};

// Intermediate values of dscom used by dsinit (initialisation only).
struct DeepCommon {
    double sinim, cosim, sinomm, cosomm, snodm, cnodm, day, emsq, gam, rtemsq;
    // The Sun's terms are sgp4unit's ss1 … ss7, sz1 … sz33; the Moon's s1 … s7, z1 … z33.
    BodyTerms sun, moon;
    double nm, em;
};

/// dscom's periodic coefficients of one body from its terms; `ze` is the body's eccentricity constant (zes, zel).
detail::BodyPeriodics body_periodics(const BodyTerms& b, double emsq, double ze) {
    detail::BodyPeriodics p;
    p.e2 = 2.0 * b.s1 * b.s6;
    p.e3 = 2.0 * b.s1 * b.s7;
    p.i2 = 2.0 * b.s2 * b.z12;
    p.i3 = 2.0 * b.s2 * (b.z13 - b.z11);
    p.l2 = -2.0 * b.s3 * b.z2;
    p.l3 = -2.0 * b.s3 * (b.z3 - b.z1);
    p.l4 = -2.0 * b.s3 * (-21.0 - 9.0 * emsq) * ze;
    p.gh2 = 2.0 * b.s4 * b.z32;
    p.gh3 = 2.0 * b.s4 * (b.z33 - b.z31);
    p.gh4 = -18.0 * b.s4 * ze;
    p.h2 = -2.0 * b.s2 * b.z22;
    p.h3 = -2.0 * b.s2 * (b.z23 - b.z21);
    return p;
}

// dscom: lunar-solar terms common to the secular and periodic deep-space parts (Vallado 2006, SDP4 dscom).
DeepCommon dscom(Record& r, double epoch, double ep, double argpp, double tc, double inclp, double nodep, double np) {
    const double zes = 0.01675, zel = 0.05490, c1ss = 2.9864797e-6, c1l = 4.7968065e-7, zsinis = 0.39785416,
                 zcosis = 0.91744867, zcosgs = 0.1945905, zsings = -0.98088458;
    DeepCommon c{};
    c.nm = np;
    c.em = ep;
    c.snodm = std::sin(nodep);
    c.cnodm = std::cos(nodep);
    c.sinomm = std::sin(argpp);
    c.cosomm = std::cos(argpp);
    c.sinim = std::sin(inclp);
    c.cosim = std::cos(inclp);
    c.emsq = c.em * c.em;
    const double betasq = 1.0 - c.emsq;
    c.rtemsq = std::sqrt(betasq);

    // Lunar-solar epoch terms.
    r.peo = 0.0;
    r.pinco = 0.0;
    r.plo = 0.0;
    r.pgho = 0.0;
    r.pho = 0.0;
    c.day = epoch + 18261.5 + tc / 1440.0;
    const double xnodce = std::fmod(4.5236020 - 9.2422029e-4 * c.day, two_pi);
    const double stem = std::sin(xnodce);
    const double ctem = std::cos(xnodce);
    const double zcosil = 0.91375164 - 0.03568096 * ctem;
    const double zsinil = std::sqrt(1.0 - zcosil * zcosil);
    const double zsinhl = 0.089683511 * stem / zsinil;
    const double zcoshl = std::sqrt(1.0 - zsinhl * zsinhl);
    c.gam = 5.8351514 + 0.0019443680 * c.day;
    double zx = 0.39785416 * stem / zsinil;
    const double zy = zcoshl * ctem + 0.91744867 * zsinhl * stem;
    zx = std::atan2(zx, zy);
    zx = c.gam + zx - xnodce;
    const double zcosgl = std::cos(zx);
    const double zsingl = std::sin(zx);

    // Solar terms first (lsflg 1), then lunar (lsflg 2).
    double zcosg = zcosgs, zsing = zsings, zcosi = zcosis, zsini = zsinis, zcosh = c.cnodm, zsinh = c.snodm;
    double cc = c1ss;
    const double xnoi = 1.0 / c.nm;
    for (int lsflg = 1; lsflg <= 2; ++lsflg) {
        BodyTerms& b = lsflg == 1 ? c.sun : c.moon;
        const double a1 = zcosg * zcosh + zsing * zcosi * zsinh;
        const double a3 = -zsing * zcosh + zcosg * zcosi * zsinh;
        const double a7 = -zcosg * zsinh + zsing * zcosi * zcosh;
        const double a8 = zsing * zsini;
        const double a9 = zsing * zsinh + zcosg * zcosi * zcosh;
        const double a10 = zcosg * zsini;
        const double a2 = c.cosim * a7 + c.sinim * a8;
        const double a4 = c.cosim * a9 + c.sinim * a10;
        const double a5 = -c.sinim * a7 + c.cosim * a8;
        const double a6 = -c.sinim * a9 + c.cosim * a10;

        const double x1 = a1 * c.cosomm + a2 * c.sinomm;
        const double x2 = a3 * c.cosomm + a4 * c.sinomm;
        const double x3 = -a1 * c.sinomm + a2 * c.cosomm;
        const double x4 = -a3 * c.sinomm + a4 * c.cosomm;
        const double x5 = a5 * c.sinomm;
        const double x6 = a6 * c.sinomm;
        const double x7 = a5 * c.cosomm;
        const double x8 = a6 * c.cosomm;

        b.z31 = 12.0 * x1 * x1 - 3.0 * x3 * x3;
        b.z32 = 24.0 * x1 * x2 - 6.0 * x3 * x4;
        b.z33 = 12.0 * x2 * x2 - 3.0 * x4 * x4;
        b.z1 = 3.0 * (a1 * a1 + a2 * a2) + b.z31 * c.emsq;
        b.z2 = 6.0 * (a1 * a3 + a2 * a4) + b.z32 * c.emsq;
        b.z3 = 3.0 * (a3 * a3 + a4 * a4) + b.z33 * c.emsq;
        b.z11 = -6.0 * a1 * a5 + c.emsq * (-24.0 * x1 * x7 - 6.0 * x3 * x5);
        b.z12 = -6.0 * (a1 * a6 + a3 * a5) + c.emsq * (-24.0 * (x2 * x7 + x1 * x8) - 6.0 * (x3 * x6 + x4 * x5));
        b.z13 = -6.0 * a3 * a6 + c.emsq * (-24.0 * x2 * x8 - 6.0 * x4 * x6);
        b.z21 = 6.0 * a2 * a5 + c.emsq * (24.0 * x1 * x5 - 6.0 * x3 * x7);
        b.z22 = 6.0 * (a4 * a5 + a2 * a6) + c.emsq * (24.0 * (x2 * x5 + x1 * x6) - 6.0 * (x4 * x7 + x3 * x8));
        b.z23 = 6.0 * a4 * a6 + c.emsq * (24.0 * x2 * x6 - 6.0 * x4 * x8);
        b.z1 = b.z1 + b.z1 + betasq * b.z31;
        b.z2 = b.z2 + b.z2 + betasq * b.z32;
        b.z3 = b.z3 + b.z3 + betasq * b.z33;
        b.s3 = cc * xnoi;
        b.s2 = -0.5 * b.s3 / c.rtemsq;
        b.s4 = b.s3 * c.rtemsq;
        b.s1 = -15.0 * c.em * b.s4;
        b.s5 = x1 * x3 + x2 * x4;
        b.s6 = x2 * x3 + x1 * x4;
        b.s7 = x2 * x4 - x1 * x3;

        if (lsflg == 1) {  // the Sun done: switch to the Moon
            zcosg = zcosgl;
            zsing = zsingl;
            zcosi = zcosil;
            zsini = zsinil;
            zcosh = zcoshl * c.cnodm + zsinhl * c.snodm;
            zsinh = c.snodm * zcoshl - c.cnodm * zsinhl;
            cc = c1l;
        }
    }

    r.zmol = std::fmod(4.7199672 + 0.22997150 * c.day - c.gam, two_pi);
    r.zmos = std::fmod(6.2565837 + 0.017201977 * c.day, two_pi);

    r.sun = body_periodics(c.sun, c.emsq, zes);
    r.moon = body_periodics(c.moon, c.emsq, zel);
    return c;
}

struct PeriodicElements {
    double ep, inclp, nodep, argpp, mp;
};

// One body's long-period periodics at mean anomaly `zm` (dpper: ses … shs for the Sun, sel … shll for the Moon).
struct PeriodicTerms {
    double e, i, l, gh, h;
};
PeriodicTerms periodic_terms(const detail::BodyPeriodics& b, double zm, double ze) {
    const double zf = zm + 2.0 * ze * std::sin(zm);
    const double sinzf = std::sin(zf);
    const double f2 = 0.5 * sinzf * sinzf - 0.25;
    const double f3 = -0.5 * sinzf * std::cos(zf);
    return {b.e2 * f2 + b.e3 * f3, b.i2 * f2 + b.i3 * f3, b.l2 * f2 + b.l3 * f3 + b.l4 * sinzf,
            b.gh2 * f2 + b.gh3 * f3 + b.gh4 * sinzf, b.h2 * f2 + b.h3 * f3};
}

// dpper: lunar-solar long-period periodics, zero at epoch by design. With `init` nothing is applied (the epoch
// call only evaluates the terms, which are then subtracted through peo … pho; those are zero in this version).
void dpper(const Record& r, double t, bool init, PeriodicElements& p) {
    const double zns = 1.19459e-5, zes = 0.01675, znl = 1.5835218e-4, zel = 0.05490;

    const PeriodicTerms sun = periodic_terms(r.sun, init ? r.zmos : r.zmos + zns * t, zes);
    const PeriodicTerms moon = periodic_terms(r.moon, init ? r.zmol : r.zmol + znl * t, zel);
    double pe = sun.e + moon.e;
    double pinc = sun.i + moon.i;
    double pl = sun.l + moon.l;
    double pgh = sun.gh + moon.gh;
    double ph = sun.h + moon.h;
    if (init) return;

    pe = pe - r.peo;
    pinc = pinc - r.pinco;
    pl = pl - r.plo;
    pgh = pgh - r.pgho;
    ph = ph - r.pho;
    p.inclp = p.inclp + pinc;
    p.ep = p.ep + pe;
    const double sinip = std::sin(p.inclp);
    const double cosip = std::cos(p.inclp);

    // Lyddane choice on the perturbed inclination (0.2 rad = 11.46°), as the GSFC version and Vallado 2006 do.
    if (p.inclp >= 0.2) {
        ph = ph / sinip;
        pgh = pgh - cosip * ph;
        p.argpp = p.argpp + pgh;
        p.nodep = p.nodep + ph;
        p.mp = p.mp + pl;
    } else {
        // Lyddane modification for small inclinations.
        const double sinop = std::sin(p.nodep);
        const double cosop = std::cos(p.nodep);
        double alfdp = sinip * sinop;
        double betdp = sinip * cosop;
        const double dalf = ph * cosop + pinc * cosip * sinop;
        const double dbet = -ph * sinop + pinc * cosip * cosop;
        alfdp = alfdp + dalf;
        betdp = betdp + dbet;
        p.nodep = std::fmod(p.nodep, two_pi);
        // AFSPC-compatible mode wraps the node, which is used without a trigonometric function next.
        if (p.nodep < 0.0 && r.mode == Sgp4OpsMode::afspc) p.nodep = p.nodep + two_pi;
        double xls = p.mp + p.argpp + cosip * p.nodep;
        const double dls = pl + pgh - pinc * p.nodep * sinip;
        xls = xls + dls;
        xls = std::fmod(xls, two_pi);  // the 2020 reference code keeps this reduction
        const double xnoh = p.nodep;
        p.nodep = std::atan2(alfdp, betdp);
        if (p.nodep < 0.0 && r.mode == Sgp4OpsMode::afspc) p.nodep = p.nodep + two_pi;
        if (std::fabs(xnoh - p.nodep) > pi) {
            if (p.nodep < xnoh)
                p.nodep = p.nodep + two_pi;
            else
                p.nodep = p.nodep - two_pi;
        }
        p.mp = p.mp + pl;
        p.argpp = xls - p.mp - cosip * p.nodep;
    }
}

// dsinit: deep-space secular rates and, for 12 h and 24 h orbits, the geopotential resonance terms.
void dsinit(Record& r, const DeepCommon& c, double tc, double xpidot, double eccsq) {
    const double q22 = 1.7891679e-6, q31 = 2.1460748e-6, q33 = 2.2123015e-7, root22 = 1.7891679e-6,
                 root44 = 7.3636953e-9, root54 = 2.1765803e-9, rptim = 4.37526908801129966e-3,  // rad/min
        root32 = 3.7393792e-7, root52 = 1.1428639e-7, znl = 1.5835218e-4, zns = 1.19459e-5;

    const double nm = c.nm;
    double em = c.em;
    double emsq = c.emsq;
    const double inclm = r.inclo;
    const double sinim = c.sinim, cosim = c.cosim;

    r.irez = 0;
    if (nm < 0.0052359877 && nm > 0.0034906585) r.irez = 1;              // one revolution per day
    if (nm >= 8.26e-3 && nm <= 9.24e-3 && em >= 0.5) r.irez = 2;         // two per day, eccentric

    // Solar secular terms.
    const double ses = c.sun.s1 * zns * c.sun.s5;
    const double sis = c.sun.s2 * zns * (c.sun.z11 + c.sun.z13);
    const double sls = -zns * c.sun.s3 * (c.sun.z1 + c.sun.z3 - 14.0 - 6.0 * emsq);
    const double sghs = c.sun.s4 * zns * (c.sun.z31 + c.sun.z33 - 6.0);
    double shs = -zns * c.sun.s2 * (c.sun.z21 + c.sun.z23);
    if (inclm < 5.2359877e-2 || inclm > pi - 5.2359877e-2) shs = 0.0;  // sgp4fix for 180° inclination
    if (sinim != 0.0) shs = shs / sinim;
    const double sgs = sghs - cosim * shs;

    // Lunar secular terms.
    r.dedt = ses + c.moon.s1 * znl * c.moon.s5;
    r.didt = sis + c.moon.s2 * znl * (c.moon.z11 + c.moon.z13);
    r.dmdt = sls - znl * c.moon.s3 * (c.moon.z1 + c.moon.z3 - 14.0 - 6.0 * emsq);
    const double sghl = c.moon.s4 * znl * (c.moon.z31 + c.moon.z33 - 6.0);
    double shll = -znl * c.moon.s2 * (c.moon.z21 + c.moon.z23);
    if (inclm < 5.2359877e-2 || inclm > pi - 5.2359877e-2) shll = 0.0;
    r.domdt = sgs + sghl;
    r.dnodt = shs;
    if (sinim != 0.0) {
        r.domdt = r.domdt - cosim / sinim * shll;
        r.dnodt = r.dnodt + shll / sinim;
    }

    // Resonance terms (the secular updates at t = 0 of the reference code change nothing and are left out).
    const double theta = std::fmod(r.gsto + tc * rptim, two_pi);
    if (r.irez == 0) return;
    const double aonv = std::pow(nm / r.g.xke, k_x2o3);

    if (r.irez == 2) {  // 12 h geopotential resonance, with the epoch eccentricity
        const double cosisq = cosim * cosim;
        em = r.ecco;
        emsq = eccsq;
        const double eoc = em * emsq;
        const double g201 = -0.306 - (em - 0.64) * 0.440;
        double g211, g310, g322, g410, g422, g520, g521, g532, g533;
        if (em <= 0.65) {
            g211 = 3.616 - 13.2470 * em + 16.2900 * emsq;
            g310 = -19.302 + 117.3900 * em - 228.4190 * emsq + 156.5910 * eoc;
            g322 = -18.9068 + 109.7927 * em - 214.6334 * emsq + 146.5816 * eoc;
            g410 = -41.122 + 242.6940 * em - 471.0940 * emsq + 313.9530 * eoc;
            g422 = -146.407 + 841.8800 * em - 1629.014 * emsq + 1083.4350 * eoc;
            g520 = -532.114 + 3017.977 * em - 5740.032 * emsq + 3708.2760 * eoc;
        } else {
            g211 = -72.099 + 331.819 * em - 508.738 * emsq + 266.724 * eoc;
            g310 = -346.844 + 1582.851 * em - 2415.925 * emsq + 1246.113 * eoc;
            g322 = -342.585 + 1554.908 * em - 2366.899 * emsq + 1215.972 * eoc;
            g410 = -1052.797 + 4758.686 * em - 7193.992 * emsq + 3651.957 * eoc;
            g422 = -3581.690 + 16178.110 * em - 24462.770 * emsq + 12422.520 * eoc;
            if (em > 0.715)
                g520 = -5149.66 + 29936.92 * em - 54087.36 * emsq + 31324.56 * eoc;
            else
                g520 = 1464.74 - 4664.75 * em + 3763.64 * emsq;
        }
        if (em < 0.7) {
            g533 = -919.22770 + 4988.6100 * em - 9064.7700 * emsq + 5542.21 * eoc;
            g521 = -822.71072 + 4568.6173 * em - 8491.4146 * emsq + 5337.524 * eoc;
            g532 = -853.66600 + 4690.2500 * em - 8624.7700 * emsq + 5341.4 * eoc;
        } else {
            g533 = -37995.780 + 161616.52 * em - 229838.20 * emsq + 109377.94 * eoc;
            g521 = -51752.104 + 218913.95 * em - 309468.16 * emsq + 146349.42 * eoc;
            g532 = -40023.880 + 170470.89 * em - 242699.48 * emsq + 115605.82 * eoc;
        }
        const double sini2 = sinim * sinim;
        const double f220 = 0.75 * (1.0 + 2.0 * cosim + cosisq);
        const double f221 = 1.5 * sini2;
        const double f321 = 1.875 * sinim * (1.0 - 2.0 * cosim - 3.0 * cosisq);
        const double f322 = -1.875 * sinim * (1.0 + 2.0 * cosim - 3.0 * cosisq);
        const double f441 = 35.0 * sini2 * f220;
        const double f442 = 39.3750 * sini2 * sini2;
        const double f522 = 9.84375 * sinim *
                            (sini2 * (1.0 - 2.0 * cosim - 5.0 * cosisq) +
                             0.33333333 * (-2.0 + 4.0 * cosim + 6.0 * cosisq));
        const double f523 = sinim * (4.92187512 * sini2 * (-2.0 - 4.0 * cosim + 10.0 * cosisq) +
                                     6.56250012 * (1.0 + 2.0 * cosim - 3.0 * cosisq));
        const double f542 = 29.53125 * sinim * (2.0 - 8.0 * cosim + cosisq * (-12.0 + 8.0 * cosim + 10.0 * cosisq));
        const double f543 = 29.53125 * sinim * (-2.0 - 8.0 * cosim + cosisq * (12.0 + 8.0 * cosim - 10.0 * cosisq));
        const double xno2 = nm * nm;
        const double ainv2 = aonv * aonv;
        double temp1 = 3.0 * xno2 * ainv2;
        double temp = temp1 * root22;
        r.d2201 = temp * f220 * g201;
        r.d2211 = temp * f221 * g211;
        temp1 = temp1 * aonv;
        temp = temp1 * root32;
        r.d3210 = temp * f321 * g310;
        r.d3222 = temp * f322 * g322;
        temp1 = temp1 * aonv;
        temp = 2.0 * temp1 * root44;
        r.d4410 = temp * f441 * g410;
        r.d4422 = temp * f442 * g422;
        temp1 = temp1 * aonv;
        temp = temp1 * root52;
        r.d5220 = temp * f522 * g520;
        r.d5232 = temp * f523 * g532;
        temp = 2.0 * temp1 * root54;
        r.d5421 = temp * f542 * g521;
        r.d5433 = temp * f543 * g533;
        r.xlamo = std::fmod(r.mo + r.nodeo + r.nodeo - theta - theta, two_pi);
        r.xfact = r.mdot + r.dmdt + 2.0 * (r.nodedot + r.dnodt - rptim) - r.no_unkozai;
    }

    if (r.irez == 1) {  // synchronous (24 h) resonance
        const double g200 = 1.0 + emsq * (-2.5 + 0.8125 * emsq);
        const double g310 = 1.0 + 2.0 * emsq;
        const double g300 = 1.0 + emsq * (-6.0 + 6.60937 * emsq);
        const double f220 = 0.75 * (1.0 + cosim) * (1.0 + cosim);
        const double f311 = 0.9375 * sinim * sinim * (1.0 + 3.0 * cosim) - 0.75 * (1.0 + cosim);
        double f330 = 1.0 + cosim;
        f330 = 1.875 * f330 * f330 * f330;
        r.del1 = 3.0 * nm * nm * aonv * aonv;
        r.del2 = 2.0 * r.del1 * f220 * g200 * q22;
        r.del3 = 3.0 * r.del1 * f330 * g300 * q33 * aonv;
        r.del1 = r.del1 * f311 * g310 * q31 * aonv;
        r.xlamo = std::fmod(r.mo + r.nodeo + r.argpo - theta, two_pi);
        r.xfact = r.mdot + xpidot - rptim + r.dmdt + r.domdt + r.dnodt - r.no_unkozai;
    }
}

// dspace: deep-space secular effects and the resonance integration (Euler-Maclaurin, 720 min steps) to m.t.
void dspace(const Record& r, double tc, MeanState& m) {
    const double fasx2 = 0.13130908, fasx4 = 2.8843198, fasx6 = 0.37448087, g22 = 5.7686396, g32 = 0.95240898,
                 g44 = 1.8014998, g52 = 1.0508330, g54 = 4.4108898, rptim = 4.37526908801129966e-3,
                 stepp = 720.0, stepn = -720.0, step2 = 259200.0;

    m.dndt = 0.0;
    const double theta = std::fmod(r.gsto + tc * rptim, two_pi);
    m.em = m.em + r.dedt * m.t;
    m.inclm = m.inclm + r.didt * m.t;
    m.argpm = m.argpm + r.domdt * m.t;
    m.nodem = m.nodem + r.dnodt * m.t;
    m.mm = m.mm + r.dmdt * m.t;
    if (r.irez == 0) return;

    // Restart from the epoch (see the class comment in sgp4.hpp).
    m.atime = 0.0;
    m.xni = r.no_unkozai;
    m.xli = r.xlamo;
    const double delt = m.t > 0.0 ? stepp : stepn;

    double ft = 0.0, xndt = 0.0, xldot = 0.0, xnddt = 0.0;
    for (;;) {
        if (r.irez != 2) {  // near-synchronous
            xndt = r.del1 * std::sin(m.xli - fasx2) + r.del2 * std::sin(2.0 * (m.xli - fasx4)) +
                   r.del3 * std::sin(3.0 * (m.xli - fasx6));
            xldot = m.xni + r.xfact;
            xnddt = r.del1 * std::cos(m.xli - fasx2) + 2.0 * r.del2 * std::cos(2.0 * (m.xli - fasx4)) +
                    3.0 * r.del3 * std::cos(3.0 * (m.xli - fasx6));
            xnddt = xnddt * xldot;
        } else {  // near half-day
            const double xomi = r.argpo + r.argpdot * m.atime;
            const double x2omi = xomi + xomi;
            const double x2li = m.xli + m.xli;
            xndt = r.d2201 * std::sin(x2omi + m.xli - g22) + r.d2211 * std::sin(m.xli - g22) +
                   r.d3210 * std::sin(xomi + m.xli - g32) + r.d3222 * std::sin(-xomi + m.xli - g32) +
                   r.d4410 * std::sin(x2omi + x2li - g44) + r.d4422 * std::sin(x2li - g44) +
                   r.d5220 * std::sin(xomi + m.xli - g52) + r.d5232 * std::sin(-xomi + m.xli - g52) +
                   r.d5421 * std::sin(xomi + x2li - g54) + r.d5433 * std::sin(-xomi + x2li - g54);
            xldot = m.xni + r.xfact;
            xnddt = r.d2201 * std::cos(x2omi + m.xli - g22) + r.d2211 * std::cos(m.xli - g22) +
                    r.d3210 * std::cos(xomi + m.xli - g32) + r.d3222 * std::cos(-xomi + m.xli - g32) +
                    r.d5220 * std::cos(xomi + m.xli - g52) + r.d5232 * std::cos(-xomi + m.xli - g52) +
                    2.0 * (r.d4410 * std::cos(x2omi + x2li - g44) + r.d4422 * std::cos(x2li - g44) +
                           r.d5421 * std::cos(xomi + x2li - g54) + r.d5433 * std::cos(-xomi + x2li - g54));
            xnddt = xnddt * xldot;
        }
        if (std::fabs(m.t - m.atime) < stepp) {
            ft = m.t - m.atime;
            break;
        }
        m.xli = m.xli + xldot * delt + xndt * step2;
        m.xni = m.xni + xndt * delt + xnddt * step2;
        m.atime = m.atime + delt;
    }

    m.nm = m.xni + xndt * ft + xnddt * ft * ft * 0.5;
    const double xl = m.xli + xldot * ft + xndt * ft * ft * 0.5;
    if (r.irez != 1)
        m.mm = xl - 2.0 * m.nodem + 2.0 * theta;
    else
        m.mm = xl - m.nodem - m.argpm + theta;
    m.dndt = m.nm - r.no_unkozai;
    m.nm = r.no_unkozai + m.dndt;
}

// The propagation proper (Vallado's sgp4()), tsince in minutes; TEME km and km/s.
TemeState propagate_record(const Record& r, double tsince) {
    const double temp4 = 1.5e-12;  // divide-by-zero guard for 180° inclination
    const double vkmpersec = r.g.radiusearthkm * r.g.xke / 60.0;
    TemeState out;
    MeanState m;
    m.t = tsince;

    // Secular gravity and atmospheric drag.
    const double xmdf = r.mo + r.mdot * m.t;
    const double argpdf = r.argpo + r.argpdot * m.t;
    const double nodedf = r.nodeo + r.nodedot * m.t;
    m.argpm = argpdf;
    m.mm = xmdf;
    const double t2 = m.t * m.t;
    m.nodem = nodedf + r.nodecf * t2;
    double tempa = 1.0 - r.cc1 * m.t;
    double tempe = r.bstar * r.cc4 * m.t;
    double templ = r.t2cof * t2;

    if (r.isimp != 1) {
        const double delomg = r.omgcof * m.t;
        const double delmtemp = 1.0 + r.eta * std::cos(xmdf);
        const double delm = r.xmcof * (delmtemp * delmtemp * delmtemp - r.delmo);
        const double temp = delomg + delm;
        m.mm = xmdf + temp;
        m.argpm = argpdf - temp;
        const double t3 = t2 * m.t;
        const double t4 = t3 * m.t;
        tempa = tempa - r.d2 * t2 - r.d3 * t3 - r.d4 * t4;
        tempe = tempe + r.bstar * r.cc5 * (std::sin(m.mm) - r.sinmao);
        templ = templ + r.t3cof * t3 + t4 * (r.t4cof + m.t * r.t5cof);
    }

    m.nm = r.no_unkozai;
    m.em = r.ecco;
    m.inclm = r.inclo;
    if (r.deep) dspace(r, m.t, m);

    if (m.nm <= 0.0) {
        out.error = Sgp4Error::mean_motion;
        return out;
    }
    const double am = std::pow(r.g.xke / m.nm, k_x2o3) * tempa * tempa;
    m.nm = r.g.xke / std::pow(am, 1.5);
    m.em = m.em - tempe;
    if (m.em >= 1.0 || m.em < -0.001) {
        out.error = Sgp4Error::eccentricity;
        return out;
    }
    if (m.em < 1.0e-6) m.em = 1.0e-6;  // avoid a divide by zero
    m.mm = m.mm + r.no_unkozai * templ;
    double xlm = m.mm + m.argpm + m.nodem;
    m.nodem = std::fmod(m.nodem, two_pi);
    m.argpm = std::fmod(m.argpm, two_pi);
    xlm = std::fmod(xlm, two_pi);
    m.mm = std::fmod(xlm - m.argpm - m.nodem, two_pi);

    // Lunar-solar periodics.
    PeriodicElements p{m.em, m.inclm, m.nodem, m.argpm, m.mm};
    double xincp = m.inclm;
    double sinip = std::sin(m.inclm);
    double cosip = std::cos(m.inclm);
    double aycof = r.aycof, xlcof = r.xlcof, con41 = r.con41, x1mth2 = r.x1mth2, x7thm1 = r.x7thm1;
    if (r.deep) {
        dpper(r, m.t, false, p);
        xincp = p.inclp;
        if (xincp < 0.0) {
            xincp = -xincp;
            p.nodep = p.nodep + pi;
            p.argpp = p.argpp - pi;
        }
        if (p.ep < 0.0 || p.ep > 1.0) {
            out.error = Sgp4Error::perturbed_eccentricity;
            return out;
        }
        // Long-period coefficients with the perturbed inclination.
        sinip = std::sin(xincp);
        cosip = std::cos(xincp);
        aycof = -0.5 * r.g.j3oj2 * sinip;
        if (std::fabs(cosip + 1.0) > 1.5e-12)
            xlcof = -0.25 * r.g.j3oj2 * sinip * (3.0 + 5.0 * cosip) / (1.0 + cosip);
        else
            xlcof = -0.25 * r.g.j3oj2 * sinip * (3.0 + 5.0 * cosip) / temp4;
    }
    const double axnl = p.ep * std::cos(p.argpp);
    double temp = 1.0 / (am * (1.0 - p.ep * p.ep));
    const double aynl = p.ep * std::sin(p.argpp) + temp * aycof;
    const double xl = p.mp + p.argpp + p.nodep + temp * xlcof * axnl;

    // Kepler's equation in the (axnl, aynl) form, corrections limited to 0.95 rad, at most 10 iterations.
    const double u = std::fmod(xl - p.nodep, two_pi);
    double eo1 = u, tem5 = 9999.9, sineo1 = 0.0, coseo1 = 0.0;
    for (int ktr = 1; std::fabs(tem5) >= 1.0e-12 && ktr <= 10; ++ktr) {
        sineo1 = std::sin(eo1);
        coseo1 = std::cos(eo1);
        tem5 = 1.0 - coseo1 * axnl - sineo1 * aynl;
        tem5 = (u - aynl * coseo1 + axnl * sineo1 - eo1) / tem5;
        if (std::fabs(tem5) >= 0.95) tem5 = tem5 > 0.0 ? 0.95 : -0.95;
        eo1 = eo1 + tem5;
    }

    // Short-period preliminaries.
    const double ecose = axnl * coseo1 + aynl * sineo1;
    const double esine = axnl * sineo1 - aynl * coseo1;
    const double el2 = axnl * axnl + aynl * aynl;
    const double pl = am * (1.0 - el2);
    if (pl < 0.0) {
        out.error = Sgp4Error::semi_latus_rectum;
        return out;
    }
    const double rl = am * (1.0 - ecose);
    const double rdotl = std::sqrt(am) * esine / rl;
    const double rvdotl = std::sqrt(pl) / rl;
    const double betal = std::sqrt(1.0 - el2);
    temp = esine / (1.0 + betal);
    const double sinu = am / rl * (sineo1 - aynl - axnl * temp);
    const double cosu = am / rl * (coseo1 - axnl + aynl * temp);
    double su = std::atan2(sinu, cosu);
    const double sin2u = (cosu + cosu) * sinu;
    const double cos2u = 1.0 - 2.0 * sinu * sinu;
    temp = 1.0 / pl;
    const double temp1 = 0.5 * r.g.j2 * temp;
    const double temp2 = temp1 * temp;

    // Short-period periodics.
    if (r.deep) {
        const double cosisq = cosip * cosip;
        con41 = 3.0 * cosisq - 1.0;
        x1mth2 = 1.0 - cosisq;
        x7thm1 = 7.0 * cosisq - 1.0;
    }
    const double mrt = rl * (1.0 - 1.5 * temp2 * betal * con41) + 0.5 * temp1 * x1mth2 * cos2u;
    su = su - 0.25 * temp2 * x7thm1 * sin2u;
    const double xnode = p.nodep + 1.5 * temp2 * cosip * sin2u;
    const double xinc = xincp + 1.5 * temp2 * cosip * sinip * cos2u;
    const double mvt = rdotl - m.nm * temp1 * x1mth2 * sin2u / r.g.xke;
    const double rvdot = rvdotl + m.nm * temp1 * (x1mth2 * cos2u + 1.5 * con41) / r.g.xke;

    // Orientation vectors, then position and velocity.
    const double sinsu = std::sin(su), cossu = std::cos(su);
    const double snod = std::sin(xnode), cnod = std::cos(xnode);
    const double sini = std::sin(xinc), cosi = std::cos(xinc);
    const double xmx = -snod * cosi;
    const double xmy = cnod * cosi;
    const double ux = xmx * sinsu + cnod * cossu;
    const double uy = xmy * sinsu + snod * cossu;
    const double uz = sini * sinsu;
    const double vx = xmx * cossu - cnod * sinsu;
    const double vy = xmy * cossu - snod * sinsu;
    const double vz = sini * cossu;
    out.position_km = {(mrt * ux) * r.g.radiusearthkm, (mrt * uy) * r.g.radiusearthkm,
                       (mrt * uz) * r.g.radiusearthkm};
    out.velocity_km_s = {(mvt * ux + rvdot * vx) * vkmpersec, (mvt * uy + rvdot * vy) * vkmpersec,
                         (mvt * uz + rvdot * vz) * vkmpersec};
    if (mrt < 1.0) out.error = Sgp4Error::decayed;  // below the Earth's surface
    return out;
}

// sgp4init: initl plus the near-Earth and deep-space constants.
void initialise(Record& r) {
    const GravityConstants& g = r.g;
    const double epoch = r.epoch_days1950;

    // initl: auxiliary epoch quantities and the un-Kozai'd mean motion.
    const double eccsq = r.ecco * r.ecco;
    const double omeosq = 1.0 - eccsq;
    const double rteosq = std::sqrt(omeosq);
    const double cosio = std::cos(r.inclo);
    const double cosio2 = cosio * cosio;
    const double ak = std::pow(g.xke / r.no_kozai, k_x2o3);
    const double d1 = 0.75 * g.j2 * (3.0 * cosio2 - 1.0) / (rteosq * omeosq);
    double del = d1 / (ak * ak);
    const double adel = ak * (1.0 - del * del - del * (1.0 / 3.0 + 134.0 * del * del / 81.0));
    del = d1 / (adel * adel);
    r.no_unkozai = r.no_kozai / (1.0 + del);
    const double ao = std::pow(g.xke / r.no_unkozai, k_x2o3);
    const double sinio = std::sin(r.inclo);
    const double po = ao * omeosq;
    const double con42 = 1.0 - 5.0 * cosio2;
    r.con41 = -con42 - cosio2 - cosio2;
    const double posq = po * po;
    const double rp = ao * (1.0 - r.ecco);
    if (r.mode == Sgp4OpsMode::afspc) {
        // AFSPC compatibility: the original sidereal time from days since 1970 (Spacetrack Report #3).
        const double ts70 = epoch - 7305.0;
        const double ds70 = std::floor(ts70 + 1.0e-8);
        const double tfrac = ts70 - ds70;
        const double c1 = 1.72027916940703639e-2, thgr70 = 1.7321343856509374, fk5r = 5.07551419432269442e-15;
        const double c1p2p = c1 + two_pi;
        r.gsto = std::fmod(thgr70 + c1 * ds70 + c1p2p * tfrac + ts70 * ts70 * fk5r, two_pi);
        if (r.gsto < 0.0) r.gsto += two_pi;
    } else {
        r.gsto = gmst_rad(epoch + 2433281.5);  // IAU-82 (Vallado's gstime)
    }

    const double ss = 78.0 / g.radiusearthkm + 1.0;
    const double qzms2ttemp = (120.0 - 78.0) / g.radiusearthkm;
    const double qzms2t = qzms2ttemp * qzms2ttemp * qzms2ttemp * qzms2ttemp;

    if (omeosq >= 0.0 || r.no_unkozai >= 0.0) {
        r.isimp = 0;
        if (rp < (220.0 / g.radiusearthkm + 1.0)) r.isimp = 1;  // perigee below 220 km: simplified drag
        double sfour = ss;
        double qzms24 = qzms2t;
        const double perige = (rp - 1.0) * g.radiusearthkm;
        if (perige < 156.0) {  // s and qoms2t altered for perigees below 156 km
            sfour = perige - 78.0;
            if (perige < 98.0) sfour = 20.0;
            const double qzms24temp = (120.0 - sfour) / g.radiusearthkm;
            qzms24 = qzms24temp * qzms24temp * qzms24temp * qzms24temp;
            sfour = sfour / g.radiusearthkm + 1.0;
        }
        const double pinvsq = 1.0 / posq;
        const double tsi = 1.0 / (ao - sfour);
        r.eta = ao * r.ecco * tsi;
        const double etasq = r.eta * r.eta;
        const double eeta = r.ecco * r.eta;
        const double psisq = std::fabs(1.0 - etasq);
        const double coef = qzms24 * std::pow(tsi, 4.0);
        const double coef1 = coef / std::pow(psisq, 3.5);
        const double cc2 = coef1 * r.no_unkozai *
                           (ao * (1.0 + 1.5 * etasq + eeta * (4.0 + etasq)) +
                            0.375 * g.j2 * tsi / psisq * r.con41 * (8.0 + 3.0 * etasq * (8.0 + etasq)));
        r.cc1 = r.bstar * cc2;
        double cc3 = 0.0;
        if (r.ecco > 1.0e-4) cc3 = -2.0 * coef * tsi * g.j3oj2 * r.no_unkozai * sinio / r.ecco;
        r.x1mth2 = 1.0 - cosio2;
        r.cc4 = 2.0 * r.no_unkozai * coef1 * ao * omeosq *
                (r.eta * (2.0 + 0.5 * etasq) + r.ecco * (0.5 + 2.0 * etasq) -
                 g.j2 * tsi / (ao * psisq) *
                     (-3.0 * r.con41 * (1.0 - 2.0 * eeta + etasq * (1.5 - 0.5 * eeta)) +
                      0.75 * r.x1mth2 * (2.0 * etasq - eeta * (1.0 + etasq)) * std::cos(2.0 * r.argpo)));
        r.cc5 = 2.0 * coef1 * ao * omeosq * (1.0 + 2.75 * (etasq + eeta) + eeta * etasq);
        const double cosio4 = cosio2 * cosio2;
        const double temp1 = 1.5 * g.j2 * pinvsq * r.no_unkozai;
        const double temp2 = 0.5 * temp1 * g.j2 * pinvsq;
        const double temp3 = -0.46875 * g.j4 * pinvsq * pinvsq * r.no_unkozai;
        r.mdot = r.no_unkozai + 0.5 * temp1 * rteosq * r.con41 +
                 0.0625 * temp2 * rteosq * (13.0 - 78.0 * cosio2 + 137.0 * cosio4);
        r.argpdot = -0.5 * temp1 * con42 + 0.0625 * temp2 * (7.0 - 114.0 * cosio2 + 395.0 * cosio4) +
                    temp3 * (3.0 - 36.0 * cosio2 + 49.0 * cosio4);
        const double xhdot1 = -temp1 * cosio;
        r.nodedot = xhdot1 + (0.5 * temp2 * (4.0 - 19.0 * cosio2) + 2.0 * temp3 * (3.0 - 7.0 * cosio2)) * cosio;
        const double xpidot = r.argpdot + r.nodedot;
        r.omgcof = r.bstar * cc3 * std::cos(r.argpo);
        r.xmcof = 0.0;
        if (r.ecco > 1.0e-4) r.xmcof = -k_x2o3 * coef * r.bstar / eeta;
        r.nodecf = 3.5 * omeosq * xhdot1 * r.cc1;
        r.t2cof = 1.5 * r.cc1;
        if (std::fabs(cosio + 1.0) > 1.5e-12)
            r.xlcof = -0.25 * g.j3oj2 * sinio * (3.0 + 5.0 * cosio) / (1.0 + cosio);
        else
            r.xlcof = -0.25 * g.j3oj2 * sinio * (3.0 + 5.0 * cosio) / 1.5e-12;
        r.aycof = -0.5 * g.j3oj2 * sinio;
        const double delmotemp = 1.0 + r.eta * std::cos(r.mo);
        r.delmo = delmotemp * delmotemp * delmotemp;
        r.sinmao = std::sin(r.mo);
        r.x7thm1 = 7.0 * cosio2 - 1.0;

        // Deep space for periods of 225 min and more.
        if ((2 * pi / r.no_unkozai) >= 225.0) {
            r.deep = true;
            r.isimp = 1;
            const double tc = 0.0;
            const DeepCommon c = dscom(r, epoch, r.ecco, r.argpo, tc, r.inclo, r.nodeo, r.no_unkozai);
            // The epoch call of dpper applies nothing (init), so the elements stay as they are.
            dsinit(r, c, tc, xpidot, eccsq);
        }

        if (r.isimp != 1) {
            const double cc1sq = r.cc1 * r.cc1;
            r.d2 = 4.0 * ao * tsi * cc1sq;
            const double temp = r.d2 * tsi * r.cc1 / 3.0;
            r.d3 = (17.0 * ao + sfour) * temp;
            r.d4 = 0.5 * temp * ao * tsi * (221.0 * ao + 31.0 * sfour) * r.cc1;
            r.t3cof = r.d2 + 2.0 * cc1sq;
            r.t4cof = 0.25 * (3.0 * r.d3 + r.cc1 * (12.0 * r.d2 + 10.0 * cc1sq));
            r.t5cof = 0.2 * (3.0 * r.d4 + 12.0 * r.cc1 * r.d3 + 6.0 * r.d2 * r.d2 + 15.0 * cc1sq * (2.0 * r.d2 + cc1sq));
        }
    }
    r.init_error = propagate_record(r, 0.0).error;
}

}  // namespace

const char* sgp4_error_text(Sgp4Error e) {
    switch (e) {
        case Sgp4Error::none: return "no error";
        case Sgp4Error::eccentricity: return "mean eccentricity is not in [-0.001, 1)";
        case Sgp4Error::mean_motion: return "mean motion is not positive";
        case Sgp4Error::perturbed_eccentricity: return "perturbed eccentricity is not in [0, 1]";
        case Sgp4Error::semi_latus_rectum: return "semi-latus rectum is negative";
        case Sgp4Error::suborbital: return "epoch elements are sub-orbital";
        case Sgp4Error::decayed: return "satellite has decayed (radius below one Earth radius)";
    }
    return "unknown SGP4 error";
}

Sgp4::Sgp4(const Tle& tle, GravityModel gravity, Sgp4OpsMode mode) : m_rec(std::make_unique<Record>()) {
    Record& r = *m_rec;
    r.tle = tle;
    r.g = gravity_constants(gravity);
    r.mode = mode;
    const double deg2rad = pi / 180.0;
    const double xpdotp = 1440.0 / (2.0 * pi);  // rev/day → rad/min
    r.no_kozai = tle.mean_motion_rev_per_day / xpdotp;
    r.bstar = tle.bstar_per_earth_radius;
    r.inclo = tle.inclination_deg * deg2rad;
    r.nodeo = tle.raan_deg * deg2rad;
    r.argpo = tle.arg_perigee_deg * deg2rad;
    r.mo = tle.mean_anomaly_deg * deg2rad;
    r.ecco = tle.eccentricity;
    double jd_whole = 0.0, jd_fraction = 0.0;
    tle.epoch.julian_date_split(jd_whole, jd_fraction);
    r.epoch_days1950 = (jd_whole + jd_fraction) - 2433281.5;
    if (!(r.no_kozai > 0.0)) {  // nothing to initialise (the formulas would divide by zero)
        r.init_error = Sgp4Error::mean_motion;
        return;
    }
    initialise(r);
}

Sgp4::~Sgp4() = default;
Sgp4::Sgp4(const Sgp4& o) : m_rec(std::make_unique<Record>(*o.m_rec)) {}
Sgp4& Sgp4::operator=(const Sgp4& o) {
    if (this != &o) m_rec = std::make_unique<Record>(*o.m_rec);
    return *this;
}

TemeState Sgp4::propagate_minutes(double minutes_since_epoch) const {
    if (!(m_rec->no_kozai > 0.0)) {
        TemeState s;
        s.error = Sgp4Error::mean_motion;
        return s;
    }
    return propagate_record(*m_rec, minutes_since_epoch);
}

TemeState Sgp4::propagate(const UtcTime& t) const {
    return propagate_minutes(t.seconds_since(m_rec->tle.epoch) / 60.0);
}

EcefState Sgp4::propagate_ecef(const UtcTime& t) const {
    const TemeState s = propagate(t);
    EcefState e;
    e.error = s.error;
    ecef_from_teme(s.position_km * 1000.0, s.velocity_km_s * 1000.0, gmst_rad(t), e.position_m, e.velocity_m_s);
    return e;
}

const Tle& Sgp4::tle() const { return m_rec->tle; }
Sgp4Error Sgp4::init_error() const { return m_rec->init_error; }
bool Sgp4::deep_space() const { return m_rec->deep; }

void ecef_from_teme(const Vec3& r_teme, const Vec3& v_teme, double gmst, Vec3& r_ecef, Vec3& v_ecef) {
    // r_pef = R3(gmst) r_teme; v_pef = R3(gmst) v_teme − ω × r_pef (Vallado 2013 §3.7, polar motion ignored).
    const double omega_earth = 7.29211514670698e-5;  // rad/s, with length of day 86400 s (Vallado teme2ecef)
    const double c = std::cos(gmst), s = std::sin(gmst);
    r_ecef = {c * r_teme.x + s * r_teme.y, -s * r_teme.x + c * r_teme.y, r_teme.z};
    const Vec3 v_rot{c * v_teme.x + s * v_teme.y, -s * v_teme.x + c * v_teme.y, v_teme.z};
    v_ecef = {v_rot.x + omega_earth * r_ecef.y, v_rot.y - omega_earth * r_ecef.x, v_rot.z};
}

}  // namespace umbra::geo
