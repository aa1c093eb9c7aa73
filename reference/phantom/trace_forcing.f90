! Written for reynolds (not PHANTOM code): appended inside PHANTOM's module `forcing`
! (src/main/forcing.f90) and called from `forceit` right after `call st_calcAccel(...)`, it
! records the forcing PHANTOM uses when the environment variable PHANTOM_TRACE is set:
! trace_accel0.txt, positions and driving accelerations at the first evaluation, and
! trace_phases.txt, for every evaluation its time, whether an OU update follows it, the mode
! count and the OU phases it used. Measurement only: it changes nothing PHANTOM computes.
subroutine trace_forcing(t,npart,xyzh,fxyzu,upd)
 real,    intent(in) :: t
 integer, intent(in) :: npart
 real,    intent(in) :: xyzh(:,:),fxyzu(:,:)
 logical, intent(in) :: upd
 character(len=16) :: val
 integer :: st, i
 logical, save :: first = .true.
 call get_environment_variable('PHANTOM_TRACE',val,status=st)
 if (st /= 0) return
 if (first) then
    open(unit=91,file='trace_accel0.txt',status='replace')
    do i=1,npart
       write(91,'(6es24.16)') xyzh(1:3,i),fxyzu(1:3,i)
    enddo
    close(91)
    open(unit=92,file='trace_phases.txt',status='replace')
    first = .false.
 endif
 write(92,'(es24.16,1x,l1,1x,i5)') t,upd,st_nmodes
 write(92,'(6es24.16)') st_OUphases(1:6*st_nmodes)
end subroutine trace_forcing
