/* The constants of the s-stage Radau IIA methods (s = 3, 5, 7) in the form the integrator uses.
 *
 * c: nodes; T, TI: the transformation with TI A^-1 T block diagonal (the real eigenvalue gamma
 * first, then 2x2 blocks of the complex pairs mu, stored as a - ib); err: weights of the
 * embedded error estimate (order s, weight 1/gamma on f(t0, y0)); dense: the collocation
 * polynomial's coefficients (Z_i = sum_k Q_k c_i^k); A: the Butcher matrix. Derived from the
 * collocation conditions (nodes: zeros of P_s - P_(s-1) on [0, 1]; A in the Legendre basis) and
 * written out exactly as binary64 (hexadecimal literals); tests/test_engine_integrator.py checks
 * them against the conditions they must satisfy.
 */
#include "internal.h"

/* s = 3 */
static const double C3[3] = {
    0x1.3d8b64657cad8p-3, 0x1.4a36c0803a6e0p-1, 0x1.0000000000000p+0};
static const double GAMMA3 = 0x1.d1a48d83e731cp+1;
static const double MU_RE3[1] = {
    0x1.572db93e0c686p+1};
static const double MU_IM3[1] = {
    -0x1.86747f2c3fcc0p+1};
static const double T3[9] = {
    0x1.75b01984e6608p-4, 0x1.0715053fb4e8dp-3, -0x1.bf6cccc37ffeep-6,
    0x1.ef09cfbeab87cp-3, -0x1.7c2eb3951e582p-3, 0x1.649b5c5d0125bp-2,
    0x1.ee9dde0d62559p-1, -0x1.d19d567e523e4p-1, 0x0.0p+0};
static const double TI3[9] = {
    0x1.14d64d09039e6p+2, 0x1.5b570c7581b1bp-2, 0x1.1562f2bdebf04p-1,
    0x1.2614a65cf8d65p+2, 0x1.70f99ce1aaeeep-2, -0x1.0c57949a59e20p-1,
    -0x1.1b1ed9d7c3a90p-1, 0x1.6a00b9a724faap+1, -0x1.4f92ea3ad981bp-1};
static const double ERR3[3] = {
    -0x1.418fd8baffe12p+3, 0x1.61d41b2d5457ep+0, -0x1.5555555555563p-2};
static const double DENSE3[9] = {
    0x1.418fd8baffe0cp+3, -0x1.9a12ce7b30920p+4, 0x1.f295c43b61434p+3,
    -0x1.61d41b2d54560p+0, 0x1.497af24bb6778p+3, -0x1.1d406ee60beccp+3,
    0x1.5555555555540p-2, -0x1.5555555555551p+1, 0x1.aaaaaaaaaaaa9p+1};
static const double A3[9] = {
    0x1.9313fe302d91fp-3, -0x1.0c6edfec18b61p-4, 0x1.8576b15adbb46p-6,
    0x1.93e3f7b234d39p-2, 0x1.2b154adc88813p-2, -0x1.545e0c7243c5cp-5,
    0x1.816fcdf1a6a5ep-2, 0x1.06648ace491f0p-1, 0x1.c71c71c71c706p-4};

/* s = 5 */
static const double C5[5] = {
    0x1.d3cc2dd8d6d30p-5, 0x1.1b7cbc26ceaa8p-2, 0x1.2acc5d7a90e52p-1,
    0x1.b8716522b33bdp-1, 0x1.0000000000000p+0};
static const double GAMMA5 = 0x1.92595ee31242dp+2;
static const double MU_RE5[2] = {
    0x1.d3edcaaa04fb4p+1, 0x1.6cdc6b397461dp+2};
static const double MU_IM5[2] = {
    -0x1.a2cc95da1852cp+2, -0x1.9ae9fbb266467p+1};
static const double T5[25] = {
    0x1.9a2d1fb890aa4p-7, 0x1.17db4b4074f33p-7, 0x1.45a9e3de9eb09p-5,
    -0x1.555c23db6aa1ep-7, 0x1.a0efe08457466p-7, 0x1.87084a1341d8fp-10,
    -0x1.56bc011e239cfp-5, -0x1.4231945a1be18p-4, -0x1.c8208fac3b670p-8,
    -0x1.6f6793486bf65p-6, 0x1.2aef0b4499c46p-4, 0x1.89b53daec1bbcp-3,
    0x1.5ec9300e7ebd9p-4, 0x1.20721d76582cdp-6, -0x1.3015397290135p-4,
    0x1.8536b0c1382c4p-2, -0x1.42ad70ca8dc97p-2, 0x1.8e8b9750d7821p-2,
    0x1.7acd4faf2d95cp-2, -0x1.7325ca79ebf21p-3, 0x1.d80da0c71ef35p-1,
    -0x1.aaf1222f365acp-1, 0x0.0p+0, 0x1.d0ac1fd8318a5p-1,
    0x0.0p+0};
static const double TI5[25] = {
    0x1.e0aa42ea49a02p+4, 0x1.bbaef6abc64d9p+3, 0x1.bd70bb1dde03dp+1,
    -0x1.0831ba83d81e1p+0, 0x1.9bcd9bd55515ep-1, -0x1.9a2b3d12c4b07p+2,
    -0x1.608fedceb1a4bp+2, 0x1.d21591b3c463dp+1, -0x1.428e01e495697p+0,
    0x1.4ef968913f6b9p-2, 0x1.1faa5829c87eep+2, -0x1.31d919fb28241p+2,
    -0x1.40a33b940e754p+0, 0x1.6b85433d24b29p+0, -0x1.144052553e8fcp-1,
    -0x1.23420c209b1c4p+5, -0x1.325964baf6628p+4, -0x1.846cd2d7ba980p-3,
    -0x1.bf924cc9bfee1p-4, 0x1.2bb0f8ef8d770p-1, 0x1.2fa21140e020bp+3,
    -0x1.5603b29d8d6f7p+3, -0x1.0e0c2f8da5086p+1, -0x1.552005ab4a254p+1,
    0x1.277655083774ep+0};
static const double ERR5[5] = {
    -0x1.bc7eb4976184dp+4, 0x1.d21bf7a91ac2ap+1, -0x1.40a6f7ab19d94p+0,
    0x1.2f1b0a045f5b6p-1, -0x1.9999999999cabp-3};
static const double DENSE5[25] = {
    0x1.bc7eb49761830p+4, -0x1.a00e434fe8ac8p+7, 0x1.06180c94f8394p+9,
    -0x1.0fea079212572p+9, 0x1.8fc658b164f3ap+7, -0x1.d21bf7a91ab80p+1,
    0x1.378893bb8b394p+6, -0x1.08e5190e3c4c6p+8, 0x1.3dad05c18acccp+8,
    -0x1.fc1766cb7c650p+6, 0x1.40a6f7ab19d30p+0, -0x1.d2adbaa2bf6a3p+4,
    0x1.13ce497c6e5ddp+7, -0x1.942e86a2e5ed8p+7, 0x1.70694d16f292ap+6,
    -0x1.2f1b0a045f4a0p-1, 0x1.c394a6014935ap+3, -0x1.219560347a0acp+6,
    0x1.ec2c660366781p+6, -0x1.00ab647b0cd57p+6, 0x1.99999999999e0p-3,
    -0x1.33333333333c7p+2, 0x1.93333333333bap+4, -0x1.66666666666bep+5,
    0x1.9333333333380p+4};
static const double A5[25] = {
    0x1.2b00db6e3fa2cp-4, -0x1.b6081b3068298p-6, 0x1.3200b8a1aa02ep-6,
    -0x1.a605c5bc79bedp-7, 0x1.4a7ccd96a883ap-8, 0x1.3aee82311a74dp-3,
    0x1.2b72b35cc065fp-3, -0x1.2a8dccf20f185p-5, 0x1.5be1ebec3e89fp-6,
    -0x1.04087814190eep-7, 0x1.1ed95fc4c15adp-3, 0x1.3224706ef9ea9p-2,
    0x1.5736d75c3ae89p-3, -0x1.16465e9a31577p-5, 0x1.669f591dfd1fap-7,
    0x1.28be58d5a7eecp-3, 0x1.1b22d582aaa24p-2, 0x1.4d9df880051c0p-2,
    0x1.07b19ee2f3aa2p-3, -0x1.015ff99971326p-6, 0x1.26534b9cb85d9p-3,
    0x1.201bca8e66371p-2, 0x1.3f4f73b8d3270p-2, 0x1.c8eab2b61c93ap-3,
    0x1.47ae147ae149ep-5};

/* s = 7 */
static const double C7[7] = {
    0x1.e05201f8c2040p-6, 0x1.2f43d5368248ap-3, 0x1.591283c00a7e0p-2,
    0x1.1e0a317ca931dp-1, 0x1.89d90550ca2b3p-1, 0x1.da989f7ef95efp-1,
    0x1.0000000000000p+0};
static const double GAMMA7 = 0x1.1dfa88c180ad8p+3;
static const double MU_RE7[3] = {
    0x1.183c83eb782a1p+2, 0x1.c9070c7855d4fp+2, 0x1.1060f36d58ad0p+3};
static const double MU_IM7[3] = {
    -0x1.456e209c08028p+3, -0x1.a7dffc0169157p+2, -0x1.a3f841231a652p+1};
static const double T7[49] = {
    0x1.1a4c036035518p-9, -0x1.0f7bbaa5a5d44p-6, 0x1.ba4169aee6b51p-8,
    -0x1.c275e19f399a6p-9, -0x1.ebca968c73c74p-9, -0x1.1bd6b4a4b7224p-10,
    0x1.3c4d0e72c0b5dp-9, -0x1.a36fdd8773aa0p-10, 0x1.dffc38ae46a5ep-6,
    -0x1.0ef46acd4158dp-6, 0x1.d36a0f553f10cp-8, 0x1.bfe1cc408e2fap-9,
    -0x1.e8db27164db3bp-15, -0x1.6cfac2a868ac1p-9, 0x1.0a04851ce1c41p-8,
    -0x1.693ddb2b8317dp-5, 0x1.726496bc7ab07p-5, -0x1.db75d056a278dp-8,
    0x1.8086c54b6820ep-8, -0x1.0d8100272cf5ep-9, -0x1.7e243f9a505b3p-12,
    0x1.020e55cc9af84p-6, 0x1.e107d42f4c9a5p-6, -0x1.04c738ace6b13p-3,
    -0x1.03751958b0562p-5, -0x1.c99b99ad8b0c2p-8, 0x1.64e9b705abf75p-9,
    -0x1.67b877b452269p-6, 0x1.cec1a9f471077p-4, 0x1.8810066531c74p-3,
    0x1.ae7003ff3edbcp-3, 0x1.2a14209080a1ap-8, -0x1.4f5a113ce8874p-3,
    0x1.6c336ec78e9ffp-4, -0x1.544f2970daad4p-4, 0x1.d561d716534b0p-2,
    -0x1.a235d811e5a75p-2, 0x1.7e9a0e461a91fp-2, 0x1.c8fb24842d910p-2,
    -0x1.de3d037c12ce0p-3, 0x1.d308b02edb062p-2, -0x1.ca8ff3bcadf14p-4,
    0x1.c345c1c7ffbb7p-1, -0x1.895ca78445839p-1, 0x0.0p+0,
    0x1.b1eb3d82bdb6cp-1, 0x0.0p+0, 0x1.bf902dbdda1a7p-1,
    0x0.0p+0};
static const double TI7[49] = {
    0x1.0221c5ec5dde7p+8, 0x1.7a25c4464c9bdp+7, 0x1.88b2d21c7bccbp+5,
    0x1.0714d91fe5380p+2, 0x1.036bb0b229b1cp+2, -0x1.8e6ec4920392cp+1,
    0x1.a5930a6d9b7bbp+0, 0x1.f50bb5ff76e39p+1, 0x1.cad2fada8c13ep+3,
    -0x1.efbfc983e9db1p+0, -0x1.62eed71c656b2p+1, 0x1.2e93f074f47edp+1,
    -0x1.79f7dfb051126p+0, 0x1.145d0c1cc9333p-1, -0x1.5f9e337ad9134p+3,
    -0x1.b185cad5acb02p-1, 0x1.21165b11ac7ddp+3, -0x1.0afcfb3d3ddfep+2,
    0x1.64f60f5967ebcp+0, -0x1.d8f5745bfa50ap-2, 0x1.ea6843e7d5ea8p-4,
    0x1.607709bf9cb79p+6, 0x1.9c8c8814f8b4dp+6, 0x1.2fe3d99230661p+2,
    -0x1.188762e7bde8cp+2, -0x1.030745232fa25p+2, 0x1.97469e41abf76p+1,
    -0x1.1b8bfdc06d087p+0, -0x1.136e0354452f3p+6, 0x1.7c2dc9510257cp+3,
    0x1.1ea5254a86812p+5, 0x1.341cff78fb733p+0, 0x1.0fa8e403f4eb7p-3,
    -0x1.1d8c804dc4ff3p+1, 0x1.25806e6ddf96bp+0, -0x1.5642c6d5d8399p+8,
    -0x1.16082cd7d3847p+8, -0x1.be65b7abfbea5p+5, -0x1.2a8506baa2a30p+1,
    0x1.ea1d203fd3097p+0, -0x1.3e71ef688c532p+0, 0x1.08238edd9f7e3p+0,
    0x1.a9e868a53aa0ep+6, -0x1.b51e6e98a0f42p+4, -0x1.6778c02314e3ap+5,
    -0x1.075e4e93916ddp+4, 0x1.01039b06a1f3fp+2, -0x1.640fcc736381ap+2,
    0x1.48f2f56f9fc39p+1};
static const double ERR7[7] = {
    -0x1.b2fed8c5355c1p+5, 0x1.c00064ae5f400p+2, -0x1.2d864d7b43ee7p+1,
    0x1.21ddb23c884a9p+0, -0x1.4b3557090bd64p-1, 0x1.8cd58d412847ep-2,
    -0x1.249249248d920p-3};
static const double DENSE7[49] = {
    0x1.b2fed8c535830p+5, -0x1.94cd5e89b3f93p+9, 0x1.10419d094f6cep+12,
    -0x1.603e24bacda79p+13, 0x1.d9ed94e4969ebp+13, -0x1.3fb1b7e6321abp+13,
    0x1.55ed411e5ddcdp+11, -0x1.c00064ae60280p+2, 0x1.27ba941540612p+8,
    -0x1.08dd064d080b7p+11, 0x1.87ebb0b53a209p+12, -0x1.1c76ea9e96dc9p+13,
    0x1.92909d32da472p+12, -0x1.bcae7ab22c5b8p+10, 0x1.2d864d7b44dc0p+1,
    -0x1.b1bf78a613b9ep+6, 0x1.09d5edca83d3fp+10, -0x1.d745c994e9384p+11,
    0x1.7ee1ed7605f7bp+12, -0x1.243662589c250p+12, 0x1.548cad4d4aeb0p+10,
    -0x1.21ddb23c8bba0p+0, 0x1.aba4aec06502dp+5, -0x1.1d0d2b89fced9p+9,
    0x1.208efb1200aefp+11, -0x1.05e41f43a6a5bp+12, 0x1.b3a251f5752d0p+11,
    -0x1.0f603544c6af8p+10, 0x1.4b3557090fd40p-1, -0x1.edb51faebc1dap+4,
    0x1.54422ec013643p+8, -0x1.6ce1ad301d20dp+10, 0x1.6528cb6048da3p+11,
    -0x1.40365062b206cp+11, 0x1.aaf332b188debp+9, -0x1.8cd58d412d500p-2,
    0x1.2923101674c4cp+4, -0x1.9fab7e980bc6fp+7, 0x1.c991114a56d87p+9,
    -0x1.d147464c588a3p+10, 0x1.b603ac10ca56fp+10, -0x1.34367afc4300bp+9,
    0x1.2492492491200p-3, -0x1.b6db6db6da820p+2, 0x1.3492492491b91p+6,
    -0x1.56db6db6daf70p+8, 0x1.6192492491f67p+9, -0x1.536db6db6d863p+9,
    0x1.ea49249249004p+7};
static const double A7[49] = {
    0x1.339439878c026p-5, -0x1.cc0a796388614p-7, 0x1.533d7e60f79d9p-7,
    -0x1.0b54f84016f44p-7, 0x1.a2abccaf980c1p-8, -0x1.2d9e3b007fb05p-8,
    0x1.df7241f37c472p-10, 0x1.4848d89e338d6p-4, 0x1.4c07bc1c40279p-4,
    -0x1.5bf69865d58cdp-6, 0x1.cac2f480aa380p-7, -0x1.4f5a928186d39p-7,
    0x1.d4cf3ae0d0d4ep-8, -0x1.70a8843d674e5p-9, 0x1.272c6b9d6de69p-4,
    0x1.5e5915f04a5d9p-3, 0x1.c0fb337b7a815p-4, -0x1.935f39fa17ca0p-6,
    0x1.e3ab0457174c7p-7, -0x1.39c318fadf2fcp-7, 0x1.e162a335787abp-9,
    0x1.361693f89244dp-4, 0x1.3b939e87c4ffdp-3, 0x1.d11ddc6d709c3p-3,
    0x1.e130ceb5140acp-4, -0x1.861dd8fa6f244p-6, 0x1.a07b16199007ap-7,
    -0x1.2e0b9375e3092p-8, 0x1.2ebeb545c9665p-4, 0x1.4a74cf0de4b8ep-3,
    0x1.a7aa0328a3e24p-3, 0x1.e563fc8a87853p-3, 0x1.a63e566e09262p-4,
    -0x1.34e7fdc37e04ep-6, 0x1.7ff80c13e0dcep-8, 0x1.31fe759e0498cp-4,
    0x1.443693ea05bd9p-3, 0x1.b69611ea1293ep-3, 0x1.c24f5110ef105p-3,
    0x1.970b5a3508121p-3, 0x1.1bb624822fe7bp-4, -0x1.09f202e443831p-7,
    0x1.3120de1741e0ep-4, 0x1.45d7547e674b5p-3, 0x1.b2e58c2545d49p-3,
    0x1.c9d728b559d26p-3, 0x1.8617b942de84fp-3, 0x1.e9f01a14371b2p-4,
    0x1.4e5e0a72f0573p-6};

int phs_tableau_get(int s, phs_tableau* tab) {
    switch (s) {
#define PHS_TABLEAU(S) \
    case S: \
        tab->s = S; tab->c = C##S; tab->gamma = GAMMA##S; tab->mu_re = MU_RE##S; tab->mu_im = MU_IM##S; \
        tab->T = T##S; tab->TI = TI##S; tab->err = ERR##S; tab->dense = DENSE##S; tab->A = A##S; \
        return PHS_OK;
    PHS_TABLEAU(3)
    PHS_TABLEAU(5)
    PHS_TABLEAU(7)
#undef PHS_TABLEAU
    default:
        return PHS_BADARG;
    }
}
